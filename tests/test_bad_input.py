"""Inputs a fuzz of the shipped configs found to crash tarek with a traceback: each is now a
clean error (exit 2, a "tarek: error:" message naming the file), never a traceback; and the
validation gaps it found (non-finite numbers, duplicate keys) are closed."""

import pytest

from tarek.apps.cli import main

BASE = "extends: ch7_pid_test1\n"
FOURIER = "trajectory: {type: fourier, frequency_hz: %s, cos_deg: [5]}\n"


@pytest.mark.parametrize(
    "text, message",
    [
        (b"robot: \xff\xfe urdf\n", "not UTF-8 text"),
        ("a: " + "[" * 1000 + "]" * 1000 + "\n", "nested too deeply"),
        (BASE + "seed: " + "7" * 5000 + "\n", "4300"),
        (BASE + "duration: !!float 'abc'\n", "abc"),
        ("extends: " + "x" * 10000 + "\n", "extends: file not found"),
        (BASE + "robot: " + "x" * 5000 + "\n", "robot: unknown robot"),  # a name too long for a file name
        (BASE + "duration: " + "[" * 990 + "]" * 990 + "\n", "a value nested too deeply to show"),
        (BASE + FOURIER % "1e308", "highest harmonic"),
        (BASE + "duration: .inf\n", "duration: Input should be a finite number"),
        (BASE + "duration: 1e300\n", "control samples, more than"),
        (BASE + "duration: 1e7\n", "control samples, more than"),
        (BASE + "controller: {type: pid, kp: .inf, kd: 20}\n", "controller.kp"),
        (BASE + "controller: {type: pid, kp: .nan, kd: 20}\n", "finite number"),
        ("extends: ch9_tarek\nestimator: {type: ekf, parameters: planar, theta_min: [.nan, 0, 0, 0]}\n", "finite"),
        (BASE + "duration: 1.0\nduration: 2.0\n", "key 'duration' is given twice (line 2 and line 3)"),
        (BASE + "seed: -1\n", "seed"),
    ],
)
def test_a_bad_config_is_one_clean_error(tmp_path, capsys, text, message):
    path = tmp_path / "bad.yaml"
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tarek: error:") and "Traceback" not in err, err[-2000:]
    assert message in err, err[-2000:]
    assert str(path) in err or "bad.yaml" in err


def test_a_bad_override_is_one_clean_error(capsys):
    assert main(["run", "ch7_pid_test1", "--set", "controller.kp={a: 1, a: 2}", "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tarek: error:") and "given twice" in err and "Traceback" not in err


SMFC = "extends: ch7_smfc\n"


@pytest.mark.parametrize(
    "text, overrides, first, problems, detail",
    [
        (SMFC + "duration: abc\n", [], "duration: Input should be a valid number", 1, None),
        (SMFC + "controller: {type: smfc, lamda: 3}\n", [], "controller.lamda: unknown key; allowed keys", 1, None),
        ("robot: urdf/two_link_arm.urdf\n", [], "duration: required key is missing; 2 more problems", 3, "trajectory"),
        (SMFC + "duration: -1\ncontrol_rate_hz: x\nseed: 1.5\nfoo: 1\n", [], "(got -1); 3 more problems", 4, "foo"),
        (SMFC, ["controller.kq=1", "duration=abc"], "; 1 more problem", 2, "--set controller.kq=1: controller.kq"),
        (SMFC, ["duration"], "--set 'duration': expected KEY=VALUE", 1, None),
    ],
    ids=["wrong type", "unknown key", "missing keys", "several problems", "bad --set", "--set without ="],
)
def test_an_invalid_config_is_one_line_and_verbose_gives_every_problem(
    tmp_path, capsys, text, overrides, first, problems, detail
):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    sets = [a for o in overrides for a in ("--set", o)]
    args = ["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots", *sets]
    assert main(args) == 2
    lines = capsys.readouterr().err.splitlines()
    origin = "--set duration=abc" if overrides == ["controller.kq=1", "duration=abc"] else path  # the first problem's
    assert len(lines) == 1 and lines[0].startswith(f"tarek: error: {origin}: ") and first in lines[0], lines
    assert lines[0].endswith(", run with --verbose for all") == (problems > 1)
    for verbose in (["--verbose", *args], [*args, "-v"]):  # before or after the command
        assert main(verbose) == 2
        details = capsys.readouterr().err.splitlines()
        assert details[0] == lines[0].removesuffix(", run with --verbose for all")
        assert len(details) == (1 + problems if problems > 1 else 1), details
        assert all(line.startswith("  ") for line in details[1:])
        if detail is not None:  # a problem only the details name
            assert detail not in lines[0] and any(detail in line for line in details), details


def test_an_error_with_lines_after_its_first_is_one_line_unless_verbose():
    """e.g. a compiler's output after a BuildError's first line."""
    from tarek.apps.cli import error_lines
    from tarek.errors import BuildError

    exc = BuildError("compiling loop.c failed (1): cc loop.c\nloop.c:3: error: x\nloop.c:4: error: y")
    assert error_lines(exc, False) == [
        "tarek: error: compiling loop.c failed (1): cc loop.c (run with --verbose for the details)"
    ]
    assert error_lines(exc, True) == [
        "tarek: error: compiling loop.c failed (1): cc loop.c",
        "  loop.c:3: error: x",
        "  loop.c:4: error: y",
    ]


#: issue 26: numbers at the edges of floating point (finite, inside the schema's bounds) whose
#: derived quantities were not finite: an inertia, a step count, a time in plant steps, a gain
EDGES = [
    ("ch7_smc_payload", "events.0.mass_kg=1e308", "events.0: payload of 1e+308 kg", "inertia"),
    ("ch7_smc_payload", "events.0.mass_kg=-1e308", "events.0: payload of -1e+308 kg", "inertia"),
    ("ch7_smc_payload", "events.0.end_s=1e308", "events.0.end_s = 1e+308 s", "plant steps"),
    ("ch7_smc_payload", "events.0.start_s=1e300", "events.0.start_s = 1e+300 s", "plant steps"),
    ("ch7_smc_payload", "plant_step_s=1e-308", "plant_step_s = 1e-308", "plant steps"),
    ("ch7_pid_test1", "control_rate_hz=1e-308", "control_rate_hz = 1e-308", "plant steps"),
    ("ch7_pid_test1", "control_rate_hz=5e-324", "control_rate_hz = 4.94066e-324", "plant steps"),
    ("ch7_pid_test1", "plant_step_s=5e-324", "plant_step_s = 4.94066e-324", "plant steps"),
    ("ch7_smc_payload", "plant.mass_scale=1e308", "plant: mass scale 1e+308", "inertia"),
    ("ch7_smc_payload", "controller_model.mass_scale=1e308", "controller_model: mass scale 1e+308", "inertia"),
    ("ch7_smc", "controller.n.0=1e-308", "n = [1e-308, 0.03]", "required_rate_hz = [inf"),
    ("ch7_smc", "controller.n.0=1e308", "n = [1e+308, 0.03]", "Q = [inf"),
    ("ch7_smc", "controller.lambda=1e308", "lambda = [1e+308, 1e+308]", "not finite"),
    ("ch7_smc", "controller.k.0=-1e308", "k = [-1e+308, 70]", "required_rate_hz = [-inf"),
    ("ch7_smc", "trajectory.amplitude_deg=1e308", "accelerations", "not finite"),
    (
        "ch7_smc_payload",
        "controller.bounds.payload_kg.link2=1e308",
        "controller.bounds: the SMC design gives numbers that are not finite",
        "Q = [inf, inf]",
    ),
    ("ch7_pid_test1", "output.record_rate_hz=1e-308", "output.record_rate_hz = 1e-308", "control sample"),
    ("ch9_tarek", "controller.lambda=1e308", "lambda = 1e+308 and n = 0.025", "N_e = lambda / n = inf"),
    ("ch9_tarek", "controller.n.1=5e-324", "n = 4.94066e-324", "N_edot = 1 / n = inf"),
    ("ch9_tarek", "estimator.initial_estimate.2=1e308", "estimator: EKF initial estimate [0.3, 0.2, 1e+308", "finite"),
]


@pytest.mark.parametrize("config, override, key_and_value, what", EDGES, ids=[e[1] for e in EDGES])
def test_a_number_at_the_edge_of_floating_point_is_one_error_line(
    capsys, recwarn, config, override, key_and_value, what
):
    """``tarek run CONFIG --set KEY=VALUE --check``: exit 2 and exactly one ``tarek: error:`` line
    naming the key and the value (no traceback, no NumPy warning)."""
    assert main(["run", config, "--set", override, "--check"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("tarek: error: "), lines
    assert key_and_value in lines[0] and what in lines[0], lines[0]
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]


def test_the_edge_commands_are_one_line_from_the_shell():
    """The four commands of issue 26 as a user types them (a new process: its stderr is all there is)."""
    import subprocess
    import sys

    for config, override, key_and_value, _ in EDGES[:6]:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "tarek.apps.cli",
                "run",
                config,
                "--set",
                override,
                "--check",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        lines = done.stderr.splitlines()
        assert done.returncode == 2 and len(lines) == 1 and lines[0].startswith("tarek: error: "), (override, lines)
        assert key_and_value in lines[0], lines[0]


def test_a_motion_too_large_for_the_dynamics_runs_and_says_so(tmp_path, capsys, recwarn):
    """A finite but huge exciting motion (cos_deg 1e308): the run diverges at its first step and
    ends like any diverged run (exit 1), the regressor's condition number is inf (it was an SVD
    that did not converge, a traceback after the run), and no NumPy warning is printed."""
    args = ["run", "ch9_tarek_exciting", "--set", "trajectory.0.cos_deg.0=1e308", "--set", "duration=0.001"]
    assert main([*args, "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 1
    captured = capsys.readouterr()
    assert "status: diverged" in captured.out and "Traceback" not in captured.err
    assert "condition number of the base regressor along it: inf" in captured.out, captured.out
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]


@pytest.mark.parametrize(
    "config, override, figure",
    [
        ("ch9_tarek_exciting", "trajectory.0.cos_deg.1=-1e308", "parameters.png"),
        ("ch7_pid_test1", "trajectory.amplitude_deg=1e308", "velocities.png"),
    ],
)
def test_the_plots_of_a_run_that_overflowed_are_written(tmp_path, capsys, recwarn, config, override, figure):
    """A huge motion diverges with values of 1e308 and inf: the figures leave out what no axis can
    show (ch9_tarek_exciting's was ValueError: arange: cannot compute length in matplotlib, after the
    run), and converting them to degrees prints no NumPy overflow warning (ch7_pid_test1's did)."""
    out = tmp_path / "out"
    assert main(["run", config, "--set", override, "--set", "duration=0.05", "--out", str(out), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "status: diverged" in captured.out and "Traceback" not in captured.err, captured.err
    assert (out / "positions.png").stat().st_size > 0 and (out / figure).stat().st_size > 0
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]
