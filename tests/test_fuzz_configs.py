"""Property: whatever a shipped config is mutated into, ``tarek run --check`` either accepts it
(exit 0) or refuses it with exactly one ``tarek: error:`` line (exit 2), never a traceback.

The mutations are the classes of the fuzz in issue 22: a number replaced by inf, nan, a huge, a
negative number or a string; a key deleted; an unknown key added; a key given twice; deep
nesting; non-UTF-8 bytes; long strings. ``--check`` loads, validates and builds the experiment
(the robot, the gain design, the events) without simulating.
"""

import contextlib
import io
import math
import re

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tarek.apps.cli import main
from tarek.config import CONFIG_DIR, shipped_names

#: their gain design makes ``--check`` take 10-17 s: left out (500 examples with them took 7.5 min,
#: 33 s without; their keys and values are those of the others, on a 7- or 6-joint arm)
SLOWEST = {"panda_smc", "panda_tarek", "panda_tarek_consistent", "ur5_smfc"}
SHIPPED = {name: (CONFIG_DIR / f"{name}.yaml").read_text() for name in shipped_names()}
MOST = sorted(set(SHIPPED) - SLOWEST)
#: where the text of a drawn value replaces a placeholder after dumping (too deep or long for yaml.dump)
PLACEHOLDER = "TAREK_FUZZ_PLACEHOLDER"

BAD_NUMBERS = st.one_of(
    st.sampled_from([math.inf, -math.inf, math.nan, 1e308, -1e308, 1e300, 1e7, -1, -1e-300, 0, 7**2000, "abc", ""]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.sampled_from([True, None, [], {}, [1, 2, 3, 4, 5, 6, 7, 8], {"type": "x"}]),
)


def _paths(node, prefix=()):
    """Every (path, value) below ``node`` (mapping keys and list indices)."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield (*prefix, key), value
        yield from _paths(value, (*prefix, key))


def _set(data, path, value):
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def _delete(data, path):
    node = data
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]


@st.composite
def mutated_configs(draw, names):
    """(name, bytes of a mutated config, what was done)."""
    name = draw(st.sampled_from(names))
    text = SHIPPED[name]
    data = yaml.safe_load(text)
    paths = list(_paths(data))
    kind = draw(
        st.sampled_from(["number", "delete", "unknown key", "twice", "nesting", "bytes", "long string", "value"])
    )
    pick = lambda candidates: draw(st.sampled_from(candidates))  # noqa: E731
    placeholder = None
    if kind == "number" and any(isinstance(v, int | float) and not isinstance(v, bool) for _, v in paths):
        path = pick([p for p, v in paths if isinstance(v, int | float) and not isinstance(v, bool)])
        _set(data, path, draw(BAD_NUMBERS))
    elif kind == "delete":
        path = pick([p for p, _ in paths if isinstance(p[-1], str)] or [("description",)])
        with contextlib.suppress(KeyError):
            _delete(data, path)
    elif kind == "unknown key":
        path = pick([p for p, v in paths if isinstance(v, dict)] + [()])
        target = data
        for key in path:
            target = target[key]
        target[draw(st.sampled_from(["kq", "durration", "Type", "extends", "x" * 300, "robot", "0"]))] = 1
    elif kind == "twice":
        lines = text.splitlines(keepends=True)
        keyed = [i for i, line in enumerate(lines) if re.match(r"\s*[A-Za-z_][\w.]*:", line)]
        i = pick(keyed)
        return name, "".join([*lines[: i + 1], lines[i], *lines[i + 1 :]]).encode(), f"line {i + 1} twice"
    elif kind == "bytes":
        raw = text.encode()
        at = draw(st.integers(0, len(raw)))
        junk = b"\xff" + draw(st.binary(max_size=8))
        return name, raw[:at] + junk + raw[at:], f"{junk!r} at byte {at}"
    else:
        path = pick([p for p, _ in paths] + [("extends",), ("robot",)])
        if kind == "nesting":
            depth = draw(st.integers(2, 2000))
            placeholder = "[" * depth + "]" * depth
        elif kind == "long string":
            placeholder = draw(st.sampled_from(["x", "é", "urdf/", "../"])) * draw(st.integers(256, 100_000))
        else:
            placeholder = None
            _set(data, path, draw(BAD_NUMBERS))
        if placeholder is not None:
            _set(data, path, PLACEHOLDER)
    out = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    if placeholder is not None:
        out = out.replace(PLACEHOLDER, placeholder if kind == "nesting" else repr(placeholder).replace("'", '"'))
    return name, out.encode(), kind


def _check(tmp_path, case):
    name, content, what = case
    path = tmp_path / f"{name}_mutated.yaml"
    path.write_bytes(content)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["run", str(path), "--check"])
    lines = err.getvalue().splitlines()
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("tarek: error: "), (name, what, lines)
    else:
        assert code == 0 and out.getvalue().startswith(f"{path.name}: valid: "), (name, what, code, lines)
    return code


FUZZ = settings(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@settings(FUZZ, max_examples=60)
@given(case=mutated_configs(MOST))
def test_a_mutated_config_is_accepted_or_one_error_line(tmp_path, case):
    _check(tmp_path, case)


@pytest.mark.slow
@settings(FUZZ, max_examples=500)
@given(case=mutated_configs(MOST))
def test_many_mutated_configs(tmp_path, case):
    _check(tmp_path, case)
