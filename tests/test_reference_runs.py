"""Every shipped config against its reference run, recorded with the Python implementation the
compiled loop replaced (``tests/reference/record.py``; at most 3 s per config, events moved into
[1, 2] s). Tolerances: max |dq| <= 1e-9 rad over the recorded samples, every numeric summary
metric within 1e-6 relative (absolute 1e-9 near zero; see ABSOLUTE for the one metric whose
scale is 1). Both backends (compiled, vm) must give the same run.

``panda_tarek`` cannot match over its whole run, and the test says why: its cautious filter and
the SMC on an indefinite-prone estimate make the loop sensitive to rounding from about 2.4 s on.
The compiled run agrees with the reference to 1e-14 rad for the first 2 s, then both drift
apart by ~1e-4 rad, exactly as the compiled run drifts from itself when q0 is moved by 1e-15 rad.
So there the test checks 1e-9 rad over the first 2 s and that the deviation from the reference
is no larger than 10x the deviation caused by that 1e-15 rad perturbation.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from tarek.config import load_config
from tarek.config.build import build, load_experiment
from tarek.outputs.metrics import summarize
from tarek.simulation.simulate import simulate

REFERENCE = Path(__file__).parent / "reference"
SUMMARIES = json.loads((REFERENCE / "summaries.json").read_text())
CONFIGS = Path(__file__).parents[1] / "configs"
NOT_COMPARED = {"wall_time_s", "backend", "build_time_s"}
#: metrics whose scale is not their own value: the SMFC bound's coupling spectral radius is compared
#: with 1, and on the two-link arms it is ~4e-8, the rounding of M^-1 M_hat's off-diagonal, which
#: differs between processors' LAPACK kernels (4.09e-8 recorded, 3.6e-8 on an AMD EPYC): 1e-6 absolute
ABSOLUTE = {"coupling_spectral_radius": 1e-6}
SLOW = {"panda_tarek", "panda_tarek_consistent"}
#: configs whose runs amplify rounding (see the module docstring): steps matched to 1e-9 rad
SENSITIVE = {"panda_tarek": 2000}


def _numbers_close(new, old, path=""):
    if isinstance(old, dict):
        for key, value in old.items():
            if key not in NOT_COMPARED:
                _numbers_close(new[key], value, f"{path}.{key}")
    elif isinstance(old, list):
        assert len(new) == len(old), path
        for i, (a, b) in enumerate(zip(new, old, strict=True)):
            _numbers_close(a, b, f"{path}[{i}]")
    elif isinstance(old, float):
        tolerance = ABSOLUTE.get(path.rsplit(".", 1)[-1], 1e-9)
        assert abs(new - old) <= max(1e-6 * abs(old), tolerance), f"{path}: {new} != {old}"
    else:
        assert new == old, path


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in sorted(SUMMARIES)]
)
def test_run_matches_the_recorded_reference(name):
    entry = SUMMARIES[name]
    config, file = load_config(CONFIGS / f"{name}.yaml", entry["overrides"])
    experiment = build(config, file)
    result = experiment.run()
    reference = np.load(REFERENCE / f"{name}.npz")
    assert result.steps == int(reference["steps"])
    q = result.q[:: int(reference["step"])]
    if name in SENSITIVE:
        matched = SENSITIVE[name]
        assert np.abs(q[:matched] - reference["q"][:matched]).max() <= 1e-9
        c = experiment.config
        q0 = experiment.pipeline.trajectory(0.0)[0] + 1e-15
        perturbed = simulate(
            experiment.plant,
            experiment.pipeline,
            c.duration,
            q0=q0,
            seed=c.seed,
            position_noise=np.deg2rad(c.measurement.position_noise_deg),
            velocity_noise=np.deg2rad(c.measurement.velocity_noise_deg_s),
        )
        assert np.abs(q - reference["q"]).max() <= 10 * np.abs(perturbed.q - result.q).max()
        return
    assert np.abs(q - reference["q"]).max() <= 1e-9
    _numbers_close(summarize(result, experiment).to_dict(), entry["summary"])


@pytest.mark.parametrize(
    "name, sets",
    [
        ("ch7_smfc_payload", ["duration=0.3", "events.0.start_s=0.1", "events.0.end_s=0.2"]),
        (
            "ch7_pid_test1",
            [
                "duration=0.5",
                "measurement.position_noise_deg=0.01",
                "controller.torque_limit_nm=[20, 4]",
                "plant.friction.viscous=0.1",
                "plant.friction.coulomb=0.2",
                "events=[{type: disturbance, torque_nm: [1.0, -0.5], start_s: 0.1, end_s: 0.3}]",
            ],
        ),
        ("ch9_tarek_noise", ["duration=0.05"]),  # the filter unrolled (SX)
        pytest.param("panda_tarek", ["duration=0.01"], marks=pytest.mark.slow),  # the filter as matrix graph (MX)
    ],
)
def test_compiled_and_vm_backends_give_the_same_run(name, sets):
    compiled = load_experiment(CONFIGS / f"{name}.yaml", sets).run()
    vm = load_experiment(CONFIGS / f"{name}.yaml", [*sets, "backend=vm"]).run()
    assert (compiled.backend, vm.backend) == ("compiled", "vm")
    # the compiled loop's sin/cos are its own (tarek/codegen/c/fast_trig.h, within 1 ulp of glibc's),
    # the vm's glibc's: the SMFC's gains near its sliding surface make a 1-ulp difference of the
    # dynamics ~3e-12 of the torque's scale (ch7_smfc_payload: 7.8e-11 N m of 30), so: 1e-11 of its
    # scale; q and v stay within 1e-12
    for key in ("q", "v", "tau", "q_ref", "q_meas"):
        tolerance = 1e-11 * max(1.0, np.abs(vm.tau).max()) if key == "tau" else 1e-12
        assert np.abs(getattr(compiled, key) - getattr(vm, key)).max() <= tolerance, key


def test_a_diverging_compiled_run_stops_with_the_message_and_keeps_its_rows():
    experiment = load_experiment(
        CONFIGS / "ch7_pid_test1.yaml",
        ["duration=1.0", "controller.torque_limit_nm=0.1", "divergence.max_position_error_deg=5"],
    )
    result = experiment.run()
    assert result.status.startswith("diverged at t = ") and "exceeds the limit of 5 deg" in result.status
    last = np.rad2deg(np.abs(result.q[-1] - result.q_ref[-1]))
    assert last.max() > 5 and np.all(np.rad2deg(np.abs(result.q[:-1] - result.q_ref[:-1])) <= 5)


def test_without_a_c_compiler_the_run_falls_back_to_the_vm_with_a_notice(monkeypatch, capsys):
    import tarek.codegen.loop as loop

    monkeypatch.setattr(loop, "c_compiler", lambda: None)
    result = load_experiment(CONFIGS / "ch7_pid_test1.yaml", ["duration=0.05"]).run()
    assert result.backend == "vm" and result.status == "ok"
    assert "no C compiler found" in capsys.readouterr().err


def test_values_a_sweep_varies_are_runtime_parameters_of_one_build():
    """Gains, the controller model's masses, the plant's masses and payload, the trajectory's
    numbers, the torque limit and the noise seed change the run but not the generated code (no
    new build)."""
    base = [
        "duration=0.2",
        "controller.torque_limit_nm=30",
        "measurement.position_noise_deg=0.001",
        "events=[{type: payload, link: link2, mass_kg: 1.0, start_s: 0.05}]",
    ]
    first = load_experiment(CONFIGS / "ch7_pid_test1.yaml", base).run()
    varied = load_experiment(
        CONFIGS / "ch7_pid_test1.yaml",
        [
            *base,
            "controller.kp=150",
            "controller_model.link_masses_kg={link2: 2.2}",
            "events.0.mass_kg=2.0",
            "plant.link_masses_kg.link1=2.1",
            "plant.mass_scale=1.05",
            "trajectory.center_deg=10",
            "controller.torque_limit_nm=25",
            "seed=3",
        ],
    ).run()
    assert varied.build_time_s == 0.0
    assert np.abs(varied.q - first.q).max() > 1e-3
