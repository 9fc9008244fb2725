"""A sweep's worker keeps each pipeline's code key per :func:`tarek.sweep.worker.code_structure`
(the pipeline's config without ``controller_model``): a Monte Carlo over the controller's model
then builds no control function only to hash it. Checked here: the controller model's numbers
do not change the generated code of any controller kind (the assumption the cache rests on,
against the code key computed from the control function); rows of runs through the cache equal
rows of the same runs each on a fresh worker state; and every kept pipeline's key is its own
control function's hash, also when runs of other structures came between."""

import tempfile
from pathlib import Path

import pytest

from tarek.config import find_config, load_config
from tarek.config.build import build_pipeline, load_robot
from tarek.store.build_context import BuildContext
from tarek.store.cache import content_hash
from tarek.sweep.worker import WorkerState, _run_one, code_structure

#: columns that measure time, not the run
TIMES = {"wall_time_s", "build_time_s", "run_time_s"}

#: the controller model changed in every way the schema allows (masses, scale, friction)
MODEL_CHANGES = [
    "controller_model.mass_scale=0.83",
    "controller_model.link_masses_kg.link2=2.9",
    "controller_model.friction.viscous=0.4",
    "controller_model.friction.coulomb=0.2",
]


def _config(name: str, *overrides: str):
    return load_config(find_config(name), [*overrides])


def _fresh_key(config, file) -> str:
    pipeline, _ = build_pipeline(config, file, load_robot(config, file))
    return content_hash([pipeline.control_function.serialize()])


@pytest.mark.parametrize(
    "name, extra",
    [
        ("ch7_pid_test1", []),
        ("ch7_pid_test1", ["controller.type=pd_gravity", "controller.gains=auto"]),
        ("ch7_smc", []),
        ("ch7_smfc", []),
    ],
)
def test_without_an_estimator_the_controller_models_numbers_do_not_change_the_generated_code(name, extra):
    base, file = _config(name, "duration=0.2", *extra)
    changed, _ = _config(name, "duration=0.2", *extra, *MODEL_CHANGES)
    assert code_structure(base) == code_structure(changed)
    assert _fresh_key(base, file) == _fresh_key(changed, file)


def test_with_an_estimator_the_controller_model_is_part_of_the_code_structure():
    base, file = _config("ch9_tarek", "duration=0.2")
    changed, _ = _config("ch9_tarek", "duration=0.2", "controller_model.mass_scale=0.83")
    assert _fresh_key(base, file) != _fresh_key(changed, file)  # the filter's code has the model's numbers
    assert code_structure(base) != code_structure(changed)  # so the cache never serves one for the other


@pytest.mark.parametrize("name", ["ch9_tarek", "ch9_tarek_noise"])
def test_a_filter_s_initial_estimate_does_not_change_the_generated_code(name):
    base, file = _config(name, "duration=0.2")
    estimate = [
        round(1.3 * float(v), 6) for v in build_pipeline(base, file, load_robot(base, file))[0].estimator.theta0
    ]
    changed, _ = _config(name, "duration=0.2", f"estimator.initial_estimate={estimate}")
    assert changed.estimator.initial_estimate != base.estimator.initial_estimate
    assert code_structure(base) == code_structure(changed)
    assert _fresh_key(base, file) == _fresh_key(changed, file)  # theta_0 is a runtime parameter


def test_code_structure_differs_when_anything_but_the_controller_model_does():
    base, _ = _config("ch7_smfc", "duration=0.2")
    for override in ("control_rate_hz=2000", "controller.torque_limit_nm=50", "duration=0.3"):
        assert code_structure(_config("ch7_smfc", "duration=0.2", override)[0]) != code_structure(base), override


def _state() -> WorkerState:
    return WorkerState(BuildContext(), Path(tempfile.mkdtemp(prefix="tarek-test-worker-")))


def _same(a: dict, b: dict) -> bool:
    keys = (set(a) | set(b)) - TIMES
    return all(a.get(k) == b.get(k) or (a.get(k) != a.get(k) and b.get(k) != b.get(k)) for k in keys)  # NaN == NaN


def test_cached_code_keys_give_the_rows_of_uncached_runs_and_are_each_pipelines_own():
    runs = [
        ("ch7_smfc", ["controller_model.mass_scale=0.9"]),
        ("ch7_smfc", ["controller_model.mass_scale=1.1"]),  # served from the cache
        ("ch7_smc", ["controller_model.mass_scale=1.1"]),  # another structure between
        ("ch7_smfc", ["controller_model.mass_scale=1.05", "control_rate_hz=5000"]),  # a changed structure
        ("ch7_smfc", ["controller_model.mass_scale=0.95"]),  # the first structure again
        ("ch9_tarek", ["controller_model.mass_scale=0.9"]),  # with an estimator: the model is structure
        ("ch9_tarek", ["controller_model.mass_scale=1.1"]),
        ("ch9_tarek", ["controller_model.mass_scale=1.1", "estimator.initial_estimate=[0.3, 0.2, 0.1, 0.01]"]),
    ]
    state = _state()
    for index, (name, overrides) in enumerate(runs):
        config, file = _config(name, "duration=0.2", *overrides)
        cached = _run_one(state, index, config, file)
        alone = _run_one(_state(), index, config, file)
        assert cached["status"] == "ok" and _same(cached, alone), (name, overrides)
    assert len(state.code_keys) == 5  # ch7_smfc at two rates, ch7_smc and ch9_tarek's two models (not its estimates)
    assert len(state.pipelines) == len(runs)
    for pipeline, _ in state.pipelines.values():
        served = pipeline.code_key
        del pipeline.code_key  # the cached_property's value: computed again from the control function
        assert served == pipeline.code_key
