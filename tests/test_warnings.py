"""``summary.json``'s ``warnings``: what a run's status does not say, each from a computed number."""

import dataclasses
from pathlib import Path

import pytest

from tarek.config.build import load_experiment
from tarek.outputs.metrics import summarize
from tarek.outputs.summary import Summary
from tarek.outputs.terminal import format_summary
from tarek.outputs.warnings import NIS_FACTOR, warnings


def _with_nis(summary, nis):
    return dataclasses.replace(summary, estimator=dataclasses.replace(summary.estimator, filter_nis_mean=nis))


def _summary(config, overrides):
    experiment = load_experiment(config, overrides)
    return summarize(experiment.run(), experiment).to_dict()


def test_a_control_rate_below_the_sliding_controller_s_required_rate_is_a_warning():
    slow = _summary("ch7_smfc", ["duration=1.0", "control_rate_hz=500"])
    assert slow["status"] == "ok"
    rate = max(slow["controller_parameters"]["required_rate_hz"])
    assert 500 < rate and any(f"below the rate the SMFC needs, {rate:.3g}" in w for w in slow["warnings"])
    assert "warning: the control rate 500 Hz" in format_summary(Summary.from_dict(slow))
    assert _summary("ch7_smfc", ["duration=1.0"])["warnings"] == []  # 10 kHz is above it


def test_reaching_the_torque_limit_is_a_warning_naming_the_joint():
    limited = _summary("ch7_pid_test1", ["duration=1.0", "controller.torque_limit_nm=[15, 100]"])
    assert max(limited["max_abs_torque_nm"]) == pytest.approx(15.0)
    assert [w for w in limited["warnings"] if "torque limit" in w] == [
        w for w in limited["warnings"] if w.startswith("the torque limit 15 N m of joint 1 was reached")
    ]
    assert len([w for w in limited["warnings"] if "torque limit" in w]) == 1
    free = _summary("ch7_pid_test1", ["duration=1.0", "controller.torque_limit_nm=100"])
    assert free["warnings"] == []


def test_a_filter_nis_far_from_the_measured_joints_count_is_a_warning():
    """ch9_tarek's R = 1e-4 rad^2 with no noise at all: NIS near 0, a warning. The bounds around
    the 2 measured joints, checked on the same run's numbers moved inside and above them. (With R
    set to the variance of simulated noise, TAREK diverges: its R is a smoothing knob.)"""
    experiment = load_experiment("ch9_tarek", ["duration=1.0"])
    result = experiment.run()
    summary = summarize(result, experiment)
    assert summary.estimator.filter_nis_mean < 2 / NIS_FACTOR
    assert any("estimator.R is far above" in w for w in summary.warnings)
    for nis, warned in ((2.0, False), (2 / NIS_FACTOR * 1.01, False), (2 * NIS_FACTOR * 1.01, True)):
        text = " ".join(warnings(result, experiment, _with_nis(summary, nis)))
        assert ("NIS" in text) == warned
    assert "far below" in " ".join(warnings(result, experiment, _with_nis(summary, 50.0)))


def test_the_default_run_says_why_its_parameter_error_grows():
    """On the difficult trajectory the base regressor is ill-conditioned; ch9_tarek_exciting's is not."""
    summary = _summary("ch9_tarek", [])
    assert summary["base_parameter_relative_error_final"] > summary["base_parameter_relative_error_initial"]
    cond = summary["base_regressor_condition_number"]
    (text,) = [w for w in summary["warnings"] if w.startswith("theta_hat ended farther")]
    assert f"along it: {cond:.3g}" in text and "tarek run ch9_tarek_exciting" in text
    exciting = _summary("ch9_tarek_exciting", [])
    assert exciting["base_regressor_condition_number"] * 20 < cond
    assert f"(condition number {exciting['base_regressor_condition_number']:.3g})" in text
    assert exciting["base_parameter_relative_error_final"] < exciting["base_parameter_relative_error_initial"]
    assert not any("farther" in w for w in exciting["warnings"])


@pytest.mark.parametrize(
    "config, overrides",
    [("ch9_tarek", []), ("ch9_tarek", ["estimator.parameters=base"]), ("panda_tarek_consistent", []), ("ch7_smfc", [])],
)
def test_every_axis_of_every_run_plot_carries_its_unit(config, overrides, tmp_path, monkeypatch):
    """y labels end in '(unit)', and the shared time axis of each figure is in seconds."""
    import re

    from matplotlib.figure import Figure

    from tarek.outputs.results import write_outputs

    labels = {}
    original = Figure.savefig

    def record(fig, path, *args, **kwargs):
        labels[Path(path).name] = [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]
        return original(fig, path, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    experiment = load_experiment(config, ["duration=0.05", *overrides])
    write_outputs(experiment.run(), experiment, tmp_path)
    assert len(labels) >= 5
    for name, axes in labels.items():
        for _, ylabel in axes:
            assert re.search(r"\([^()]+\)$", ylabel), (name, ylabel)
        assert axes[-1][0] == "time (s)", name
    if "parameters.png" in labels:
        units = {ylabel.split("\n")[-1] for _, ylabel in labels["parameters.png"]}
        assert units <= {"(kg m^2)", "(kg)", "(kg m)", "(ln sqrt(kg))", "(ln m)", "(m)"}


def test_beyond_the_urdf_limits_and_out_of_the_layer_are_warnings():
    """panda_tarek ended 'ok' without a word although it commands 121 N m on joints the URDF limits
    to 12 N m, moves joint 7 at 10 rad/s (limit 2.61) and |s| leaves the layer after reaching it."""
    summary = _summary("panda_tarek", [])
    text = " | ".join(summary["warnings"])
    assert "joint panda_joint6's torque reached" in text and "above its URDF limit 12 N m" in text
    assert "panda_joint7's speed reached" in text and "above its URDF limit 2.61 rad/s" in text
    assert "left the boundary layer after reaching it" in text
    assert not [w for w in _summary("ch7_smfc", ["duration=1.0"])["warnings"] if "URDF" in w or "layer" in w]
