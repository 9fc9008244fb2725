"""Property: whatever a shipped config is mutated into, ``tarek run --check`` either accepts it
(exit 0) or refuses it with exactly one ``tarek: error:`` line (exit 2), never a traceback nor a
NumPy RuntimeWarning.

The mutations are the classes of the fuzz in issue 22: a number replaced by inf, nan, a huge, a
negative number or a string; a key deleted; an unknown key added; a key given twice; deep
nesting; non-UTF-8 bytes; long strings; and the number extremes of issue 26 in any numeric key
(+-1e308, 1e-308, subnormals, -0.0, and the floats just past and just inside the key's bounds, as
the schema declares them). ``--check`` loads, validates and builds the experiment (the robot, the
gain design, the events) without simulating.

The examples are drawn as the hypothesis profile of tests/conftest.py says: derandomized by
default (the same examples on every run, so a red CI means a change of code), new ones with
``TAREK_FUZZ=explore`` (docs/testing.md). Every failure found becomes an ``@example`` row below.
"""

import contextlib
import io
import math
import re
import typing
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from tarek.apps.cli import main
from tarek.config import CONFIG_DIR, shipped_names
from tarek.config.schema import ExperimentConfig
from tarek.control import CONTROLLERS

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

#: the extremes of a float: the largest, the smallest normal and subnormal, negative zero
EXTREMES = [1e308, -1e308, 1.7976931348623157e308, 1e-308, -1e-308, 2.2250738585072014e-308, 5e-324, -5e-324, -0.0]


def _models(annotation):
    """The pydantic models an annotation (a union, a list, an Annotated, an Optional) may hold."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for arg in typing.get_args(annotation):
        yield from _models(arg)


def _field(classes, key, node):
    """(the model, the field) of ``key`` in a mapping ``node`` that one of ``classes`` validates."""
    for cls in classes:
        kind = cls.model_fields.get("type")
        if kind is not None and isinstance(node, dict) and node.get("type") not in typing.get_args(kind.annotation):
            continue
        for name, info in cls.model_fields.items():
            if key in (name, info.alias):
                return cls, name, info
    return None


def bounds(data, path) -> list[float]:
    """The bounds the schema declares for the number at ``path`` of config ``data``: ``gt``, ``ge``,
    ``lt``, ``le`` of its field, and a controller's gain's minimum (its Tunable); [] if none."""
    classes: list = [ExperimentConfig]
    node, found = data, None
    for key in path:
        if isinstance(key, str):
            found = _field(classes, key, node)
            if found is None:
                return []
            classes = list(_models(found[2].annotation))
        node = node.get(key, {}) if isinstance(node, dict) else node[key]
    if found is None:
        return []
    cls, name, info = found
    out = [getattr(m, b) for m in info.metadata for b in ("gt", "ge", "lt", "le") if getattr(m, b, None) is not None]
    kind = getattr(cls.model_fields.get("type"), "annotation", None)
    for controller in CONTROLLERS.values():
        if controller.spec is cls or (kind is not None and controller.kind in typing.get_args(kind)):
            out += [t.minimum for t in controller.tunables if t.name in (name, info.alias) and t.minimum is not None]
    return [float(b) for b in out if isinstance(b, int | float)]


def _numbers(cls: type[BaseModel], prefix=()):
    """The paths of the numeric keys of ``cls`` and of the blocks it always has (not a union or a list
    of them): a number, an optional number or a per-joint list (a number is a list of one)."""
    for name, info in cls.model_fields.items():
        key, annotation = (*prefix, info.alias or name), info.annotation
        args = set(typing.get_args(annotation)) | {annotation}
        inner = {a for arg in args for a in (arg, *typing.get_args(arg))}
        models = list(_models(annotation))
        if len(models) == 1 and typing.get_origin(annotation) is not list:
            yield from _numbers(models[0], key)
        elif models or typing.get_origin(annotation) is dict:
            continue
        elif inner & {int, float}:
            yield key


#: the numeric keys every experiment has, whether its file sets them or not
SCHEMA_NUMBERS = sorted(_numbers(ExperimentConfig))


def edges(data, path) -> list[float]:
    """The extremes, and the floats just below and just above each bound of ``path``."""
    return EXTREMES + [
        x for b in bounds(data, path) for x in (math.nextafter(b, -math.inf), b, math.nextafter(b, math.inf))
    ]


def _paths(node, prefix=()):
    """Every (path, value) below ``node`` (mapping keys and list indices)."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield (*prefix, key), value
        yield from _paths(value, (*prefix, key))


def _set(data, path, value):
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(node, dict) else node[key]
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
        st.sampled_from(
            ["number", "extreme", "delete", "unknown key", "twice", "nesting", "bytes", "long string", "value"]
        )
    )
    pick = lambda candidates: draw(st.sampled_from(candidates))  # noqa: E731
    placeholder = None
    numbers = [p for p, v in paths if isinstance(v, int | float) and not isinstance(v, bool)]
    if kind == "extreme":
        numbers = sorted({*numbers, *SCHEMA_NUMBERS}, key=str)
    if kind in ("number", "extreme") and numbers:
        path = pick(numbers)
        value = draw(BAD_NUMBERS) if kind == "number" else pick(edges(data, path))
        _set(data, path, value)
        kind = f"{'.'.join(map(str, path))} = {value!r}"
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


def mutation(name: str, key: str, value) -> tuple[str, bytes, str]:
    """A case of :func:`mutated_configs` by hand: shipped config ``name`` with ``key`` (dotted,
    list items by index) set to ``value``."""
    data = yaml.safe_load(SHIPPED[name])
    path = tuple(int(k) if k.isdigit() else k for k in key.split("."))
    node = data
    for k in path[:-1]:
        node = node.setdefault(k, {}) if isinstance(node, dict) else node[k]
    node[path[-1]] = value
    return name, yaml.safe_dump(data, sort_keys=False, allow_unicode=True).encode(), f"{key} = {value!r}"


#: every failure the fuzz found, as a regression row (the first: a CI run of issue 26)
REGRESSIONS = [
    mutation("ch7_smc_payload", "events.0.mass_kg", 1e308),
    mutation("ch7_smc_payload", "events.0.end_s", 1e308),
    mutation("ch7_smc_payload", "plant_step_s", 1e-308),
    mutation("ch7_pid_test1", "control_rate_hz", 1e-308),
    mutation("ch7_pid_test1", "control_rate_hz", 5e-324),
    mutation("ch7_pid_test1", "plant_step_s", 5e-324),
    mutation("ch7_smc_payload", "plant.mass_scale", 1e308),
    mutation("ch7_smc_payload", "controller_model.mass_scale", 1e308),
    mutation("ch7_smfc", "controller_model.link_masses_kg.link1", 1e308),
    mutation("ch7_smc", "controller.n", [1e-308, 0.03]),
    mutation("ch7_smc", "trajectory.amplitude_deg", 1e308),
    mutation("ch7_smfc", "controller.lambda", 1e308),
    mutation("ch9_tarek", "controller.n", 5e-324),
    mutation("ch9_tarek", "estimator.initial_estimate", [0.3, 0.2, 1e308, 0.0]),
]


def _examples(test):
    for case in reversed(REGRESSIONS):
        test = example(case=case)(test)
    return test


def _check(tmp_path, case):
    name, content, what = case
    path = tmp_path / f"{name}_mutated.yaml"
    path.write_bytes(content)
    out, err = io.StringIO(), io.StringIO()
    with (
        warnings.catch_warnings(record=True) as caught,
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        warnings.simplefilter("always")
        code = main(["run", str(path), "--check"])
    lines = err.getvalue().splitlines()
    numpy = [f"{w.filename}:{w.lineno}: {w.message}" for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numpy, (name, what, numpy)  # what a raw NumPy warning meant is an error, a tarek warning or nothing
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("tarek: error: "), (name, what, lines)
    else:
        assert code == 0 and out.getvalue().startswith(f"{path.name}: valid: "), (name, what, code, lines)
    return code


FUZZ = settings(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@settings(FUZZ, max_examples=60)
@given(case=mutated_configs(MOST))
@_examples
def test_a_mutated_config_is_accepted_or_one_error_line(tmp_path, case):
    _check(tmp_path, case)


@pytest.mark.slow
@settings(FUZZ, max_examples=500)
@given(case=mutated_configs(MOST))
@_examples
def test_many_mutated_configs(tmp_path, case):
    _check(tmp_path, case)
