"""The typed summary: summary.json round-trips through it, its metrics are exactly the numeric
fields a sweep tabulates, and its status is an enum with its message."""

import json

import pytest

import tarek
from tarek.blocks.status import RunStatus
from tarek.config.build import load_experiment
from tarek.outputs.summary import Summary


@pytest.mark.parametrize("config", ["ch7_pid_test1", "ch9_tarek"])
def test_summary_json_round_trips_and_the_metrics_are_numbers(config):
    experiment = load_experiment(config, ["duration=1.2"])
    summary = tarek.run(experiment).summary
    data = json.loads(json.dumps(summary.to_dict()))
    assert Summary.from_dict(data) == summary
    keys = list(data)
    assert keys[:5] == ["config", "robot", "joints", "controller", "controller_parameters"]
    assert keys[keys.index("build_time_s") + 1 : keys.index("build_time_s") + 3] == ["status", "run_status"]
    assert keys[-1] == "warnings"
    metrics = summary.metrics()
    for name, value in metrics.items():
        values = value if isinstance(value, list) else [value]
        assert all(v is None or isinstance(v, (int, float)) for v in values), name
    text = {"config", "robot", "joints", "controller", "controller_parameters", "backend", "status", "warnings"}
    assert not text & set(metrics) and {"theta_names", "theta_units"}.isdisjoint(metrics)
    assert ("theta_hat_final" in metrics) == (config == "ch9_tarek")
    assert ("boundary_layer_n" in metrics) == (config == "ch9_tarek")


def test_a_diverged_run_has_its_status_and_message():
    experiment = load_experiment("ch7_pid_test1", ["divergence.max_position_error_deg=0.5"])
    summary = tarek.run(experiment).summary
    assert summary.run_status is RunStatus.ERROR_LIMIT and not summary.ok
    assert summary.message.startswith("diverged at t = ") and "exceeds the limit of 0.5 deg" in summary.message
    data = summary.to_dict()
    assert data["status"] == summary.message and data["run_status"] == "error_limit"
    assert Summary.from_dict(data).run_status is RunStatus.ERROR_LIMIT


def test_the_old_spellings_warn_once_and_give_the_same_summary():
    """Experiment.summary(result) and unpacking cosimulate's result are deprecated for one
    release: each warns once (FutureWarning, naming the new spelling) and gives what the new one does."""
    from tarek import deprecation

    experiment = load_experiment("ch7_pid_test1", ["duration=0.2"])
    run = tarek.run(experiment)
    deprecation._warned.clear()
    with pytest.warns(FutureWarning, match=r"Experiment.summary\(result\) is deprecated .* tarek.run\(experiment\)"):
        old = experiment.summary(run.result)
    assert old.to_dict() == run.summary.to_dict()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        experiment.summary(run.result)  # once per process: no second warning
    with pytest.warns(FutureWarning, match="unpacking cosimulate"):
        result, same = run
    assert result is run.result and same is experiment
