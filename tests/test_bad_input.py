"""Inputs a fuzz of the shipped configs found to crash tarek with a traceback: each is now a
clean error (exit 2, a "tarek: error:" message naming the file), never a traceback; and the
validation gaps it found (non-finite numbers, duplicate keys) are closed."""

import pytest

from tarek.cli import main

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
