"""The gain design is computed once per content (tarek.store.memo): read back bit for bit, recomputed
when any input changes or the stored file does not verify, and never an error when the cache
cannot be written."""

import dataclasses

import numpy as np
import pytest

from tarek.config.build import load_experiment
from tarek.control.bounds import Uncertainty, operating_region, smc_gains, smfc_gains, stored_gains


@pytest.fixture(scope="module")
def design():
    experiment = load_experiment("ch7_pid_test1")
    model = experiment.pipeline.controller.model
    region = operating_region(experiment.pipeline.trajectory, experiment.duration)
    uncertainty = Uncertainty(mass_error={1: 0.88, 2: 0.76}, torque_bound=0.5)
    return model, uncertainty, region


def _equal(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(dataclasses.astuple(a), dataclasses.astuple(b), strict=True))


@pytest.mark.parametrize(("gains", "third"), [(smfc_gains, 1.0), (smc_gains, 5.0)])
def test_stored_gains_are_the_computed_ones_bit_for_bit_and_computed_once(
    design, gains, third, tmp_path, monkeypatch, capsys
):
    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path))
    model, uncertainty, region = design
    args = (model, uncertainty, region, np.array([20.0, 20.0]), np.array([0.5, 0.5]), np.full(2, third))
    direct = gains(*args)
    first = stored_gains(gains, *args)
    assert "designing the" in capsys.readouterr().err
    second = stored_gains(gains, *args)
    assert capsys.readouterr().err == ""  # read back, not designed again
    assert _equal(direct, first) and _equal(direct, second)
    other = stored_gains(gains, model, uncertainty, region, np.array([21.0, 20.0]), *args[4:])
    assert "designing the" in capsys.readouterr().err and not _equal(direct, other)
    heavier = stored_gains(gains, model, Uncertainty(mass_error={1: 0.9, 2: 0.76}, torque_bound=0.5), *args[2:])
    assert "designing the" in capsys.readouterr().err and not _equal(direct, heavier)
    assert len(list((tmp_path / "memo").glob("*.json"))) == 3


def test_a_stored_design_that_does_not_verify_is_designed_again(design, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path))
    model, uncertainty, region = design
    args = (model, uncertainty, region, np.array([20.0, 20.0]), np.array([0.5, 0.5]), np.ones(2))
    direct = stored_gains(smfc_gains, *args)
    (stored,) = (tmp_path / "memo").glob("*.json")
    text = stored.read_text()
    k = text.index('"K": [') + len('"K": [')
    stored.write_text(text[:k] + ("9" if text[k] != "9" else "8") + text[k + 1 :])  # one digit of K changed
    capsys.readouterr()
    again = stored_gains(smfc_gains, *args)
    assert "does not verify; computing it again" in capsys.readouterr().err
    assert _equal(direct, again)
    stored.write_text("{not json")
    assert _equal(direct, stored_gains(smfc_gains, *args))


def test_a_cache_that_cannot_be_created_only_costs_the_design(design, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("TAREK_CACHE_DIR", str(blocker / "sub"))
    model, uncertainty, region = design
    args = (model, uncertainty, region, np.array([20.0, 20.0]), np.array([0.5, 0.5]), np.ones(2))
    assert _equal(stored_gains(smfc_gains, *args), smfc_gains(*args))


def test_the_stored_fuzzy_rule_table_is_the_compiled_one_bit_for_bit(tmp_path, monkeypatch, capsys):
    """The SMFC's rule table (1.6 s of rule evaluation on a 121 x 121 grid) is stored too, and
    read back equal to the table compiled in this process."""
    from tarek.control.smfc import phase_plane_table

    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path))
    phase_plane_table.cache_clear()
    first, u_max, _ = phase_plane_table(7, "min", "centroid", 41)
    assert "compiling the fuzzy rule table (41 x 41)" in capsys.readouterr().err
    phase_plane_table.cache_clear()
    second, u_max_again, _ = phase_plane_table(7, "min", "centroid", 41)
    assert capsys.readouterr().err == ""
    assert np.array_equal(first.values, second.values) and u_max == u_max_again
    assert all(np.array_equal(a, b) for a, b in zip(first.axes, second.axes, strict=True))
    phase_plane_table.cache_clear()


@pytest.mark.parametrize("fault", ["full disk", "read-only"])
def test_a_value_that_cannot_be_stored_says_so_and_leaves_no_temporary_file(fault, tmp_path, monkeypatch, capsys):
    """The notice says "stored" only once the value is stored; a write that fails (ENOSPC in the
    middle of the file, or a memo folder that cannot be written) removes its temporary file."""
    import errno
    import json
    import os

    from tarek.store import memo

    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path))
    folder = tmp_path / "memo"
    folder.mkdir()
    if fault == "full disk":

        def dump(data, f):
            f.write('{"sha256": "')
            f.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(memo.json, "dump", dump)
    else:
        monkeypatch.setattr(memo.tempfile, "NamedTemporaryFile", _refuse)
    value = memo.memoized("test", ["a"], lambda: [1.5], lambda v: v, lambda d: d, lambda: "the test value")
    assert value == [1.5]
    assert capsys.readouterr().err == "tarek: the test value: done, not stored (the cache cannot be written)\n"
    assert list(folder.iterdir()) == []
    monkeypatch.undo()
    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path))
    memo.memoized("test", ["a"], lambda: [1.5], lambda v: v, lambda d: d, lambda: "the test value")
    assert capsys.readouterr().err == "tarek: the test value: done, stored for the next run\n"
    (stored,) = folder.iterdir()
    assert json.loads(stored.read_text())["value"] == [1.5]


def _refuse(*args, **kwargs):
    import errno
    import os

    raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
