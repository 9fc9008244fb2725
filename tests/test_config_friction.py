"""Config friction (issue 28 item 7): an unknown key gets a did-you-mean and, when it misspells a
missing required key, is the one problem shown (not the missing key it causes); ``--set
BLOCK.type=X`` replaces the block instead of merging the old type's keys into the new one; an
error a ``--set`` caused names the ``--set``, not the file."""

import re

import pytest

from tarek.apps.cli import main
from tarek.config import CONFIG_DIR, load_config
from tarek.errors import ConfigError

PID = (CONFIG_DIR / "ch7_pid_test1.yaml").read_text()


def _error(tmp_path, text: str, overrides=()) -> ConfigError:
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path, list(overrides))
    return info.value


def test_a_misspelled_required_key_is_the_one_problem_shown_with_did_you_mean(tmp_path):
    """The issue's case: `kdd:` reported "controller.kd: required key is missing; 1 more problem"."""
    exc = _error(tmp_path, PID.replace("  kd: 20", "  kdd: 20"))
    assert re.fullmatch(
        rf"{re.escape(str(tmp_path / 'exp.yaml'))}: controller\.kdd: unknown key; "
        r"allowed keys here: anti_windup, gains, kd, ki, kp, .*; "
        r"did you mean kd\?",  # kd is required unless gains: auto, which a model check says once the keys are known
        str(exc),
    ), str(exc)
    assert exc.details == ()  # one problem: the missing kd is its consequence


def test_a_misspelled_top_level_key_and_an_optional_one(tmp_path):
    exc = _error(tmp_path, PID.replace("duration:", "durration:"))
    assert str(exc).endswith("did you mean duration? (duration: required, missing)") and exc.details == ()
    exc = _error(tmp_path, PID + "seeed: 3\n")  # seed is optional: nothing is missing
    assert str(exc).endswith("seeed: unknown key; allowed keys here: " + str(exc).split("here: ")[1])
    assert str(exc).endswith("; did you mean seed?")
    exc = _error(tmp_path, PID.replace("  kd: 20", "  kd: 20\n  kq: 1"))  # nothing close enough
    assert "did you mean" not in str(exc)


def test_the_folded_problem_takes_the_missing_keys_place_among_the_others(tmp_path):
    exc = _error(tmp_path, PID.replace("  kd: 20", "  kdd: 20").replace("duration: 6.28", "duration: abc"))
    assert len(exc.details) == 2
    assert exc.details[0].startswith("duration: Input should be a valid number")
    assert exc.details[1].startswith("controller.kdd: unknown key") and "did you mean kd?" in exc.details[1]
    assert not any("required key is missing" in line for line in exc.details)


def test_an_unknown_type_gets_a_did_you_mean(tmp_path):
    exc = _error(tmp_path, PID.replace("type: difficult", "type: dificult"))
    assert str(exc).endswith("trajectory: unknown type 'dificult'; allowed: " + str(exc).split("allowed: ")[1])
    assert str(exc).endswith("; did you mean 'difficult'?")


def test_set_type_replaces_the_block_as_a_file_giving_it_would():
    """The issue's case: `--set trajectory.type=constant` on a config whose trajectory is `difficult`
    (center_deg, amplitude_deg) failed on the old type's keys; now it is the block `{type: constant}`
    and the keys other --set give are kept, before or after it."""
    config, _ = load_config("ch7_pid_test1", ["trajectory.type=constant"])
    assert config.trajectory[0].type == "constant" and set(config.trajectory[0].model_fields_set) <= {"type"}
    for order in (
        ["trajectory.type=constant", "trajectory.value_deg=10"],
        ["trajectory.value_deg=10", "trajectory.type=constant"],
    ):
        config, _ = load_config("ch7_pid_test1", order)
        expected, _ = load_config("ch7_pid_test1", ["trajectory={type: constant, value_deg: 10}"])
        assert config.model_dump() == expected.model_dump(), order
    same, _ = load_config("ch7_pid_test1", ["trajectory.type=difficult"])  # the same type: nothing dropped
    assert same.model_dump() == load_config("ch7_pid_test1")[0].model_dump()


def test_a_key_the_replaced_block_needs_names_the_set_and_says_how_to_give_it():
    with pytest.raises(ConfigError) as info:
        load_config("ch7_pid_test1", ["controller.type=smc"])
    assert re.match(
        r"--set controller\.type=smc: controller\.(\w+): required key is missing \(the --set replaced controller "
        r"with a block of the new type: add --set controller\.\1=VALUE\)",
        str(info.value),
    ), str(info.value)
    assert "kp" not in str(info.value).split("(")[0] and "ch7_pid_test1.yaml" not in str(info.value)


def test_an_error_a_set_caused_names_the_set_not_the_file():
    with pytest.raises(ConfigError) as info:
        load_config("ch7_pid_test1", ["controller.kp=abc"])
    assert str(info.value) == (
        "--set controller.kp=abc: controller.kp: Input should be a valid number, unable to parse string as a "
        "number (got 'abc')"
    )
    with pytest.raises(ConfigError, match=r"^--set trajectory\.type=constnt: trajectory: unknown type 'constnt'"):
        load_config("ch7_pid_test1", ["trajectory.type=constnt"])
    with pytest.raises(
        ConfigError,
        match=r"^--set controller=\{type: pid, kp: 1\}: controller: kd: required key is missing \(or gains: auto",
    ):
        load_config("ch7_pid_test1", ["controller={type: pid, kp: 1}"])


def test_a_files_problem_still_names_the_file_beside_a_sets(tmp_path):
    exc = _error(tmp_path, PID.replace("  kd: 20", "  kd: fast"), ["duration=abc"])
    assert sorted(exc.details) == [
        "--set duration=abc: duration: Input should be a valid number, unable to parse string as a number (got 'abc')",
        "controller.kd: Input should be a valid number, unable to parse string as a number (got 'fast')",
    ]
    first = exc.details[0]
    assert (
        str(exc) == (first if first.startswith("--set") else f"{tmp_path / 'exp.yaml'}: {first}") + "; 1 more problem"
    )


@pytest.mark.parametrize(
    "override, message",
    [
        ("controller.kp=[1, 2, 3]", "controller.kp: 3 values given, the robot has 2 joints"),
        ("robot=kinvoa", "robot: unknown robot 'kinvoa'"),
    ],
)
def test_an_error_found_when_building_names_the_set(capsys, override, message):
    assert main(["run", "ch7_pid_test1", "--check", "--set", override]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"tarek: error: --set {override}: {message}") and "ch7_pid_test1.yaml" not in err
