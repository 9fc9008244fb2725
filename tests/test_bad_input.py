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
        (SMFC, ["controller.kq=1", "duration=abc"], "; 1 more problem", 2, "controller.kq: unknown key"),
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
    assert len(lines) == 1 and lines[0].startswith(f"tarek: error: {path}: ") and first in lines[0], lines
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
