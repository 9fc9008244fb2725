"""Loading configs: find a file or a shipped name, merge ``extends:``, apply ``--set``, validate.

:func:`load_config` reads a YAML file, merges it onto the file it ``extends:`` (a path relative
to the file, or a shipped config's name; recursively; mappings merge key by key unless their
``type`` differs, everything else is replaced), applies command-line overrides (``--set
controller.kp=150``; the value is parsed as YAML; ``--set trajectory.type=X`` with another type
than the block's replaces the block, as ``extends:`` does: the keys of the old type are dropped,
those other ``--set`` give are kept), and validates the result. Unknown keys, wrong
types, missing required keys and impossible values raise one :class:`~tarek.errors.ConfigError`
that names the file (or the ``--set`` that caused it), the key and what is allowed
(:mod:`.explain`). Checks that need the robot (list lengths, link names) happen when the
experiment is built (:mod:`tarek.simulation.experiment`) and raise the same error
(:func:`named_by_override` makes those a ``--set`` caused name it).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from tarek.config.explain import Override, explain
from tarek.errors import ConfigError
from tarek.shipped import SHIPPED_ROOT

__all__ = [
    "load_config",
    "parse_yaml",
    "read_yaml",
    "read_config_data",
    "validate",
    "apply_override",
    "apply_overrides",
    "named_by_override",
    "set_key",
    "format_override",
    "shipped_names",
    "find_config",
    "CONFIG_DIR",
    "OTHER_KINDS",
]

CONFIG_DIR = SHIPPED_ROOT / "configs"


def load_config(
    path: str | Path, overrides: Sequence[str] = (), schema: type[BaseModel] | None = None, shipped: str = "*.yaml"
) -> tuple[Any, Path]:
    """Load, merge ``extends:``, apply ``KEY=VALUE`` overrides and validate against ``schema``
    (default :class:`ExperimentConfig`).

    Returns the config and the resolved path of its file. ``path`` may also be the
    name of a shipped config (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``); ``shipped`` is the
    pattern listing them in the not-found message.
    """
    data, file = read_config_data(path, shipped)
    applied = apply_overrides(data, overrides, file)
    return validate(data, file, schema, applied), file


def validate(
    data: dict, file: Path | str, schema: type[BaseModel] | None = None, overrides: Sequence[Override] = ()
) -> Any:
    """Validate merged config data; errors name ``file`` (or the one of ``overrides`` that caused
    them), the key and what is allowed."""
    if schema is None:
        from tarek.config.schema import ExperimentConfig

        schema = ExperimentConfig
    try:
        return schema.model_validate(data)
    except ValidationError as exc:
        raise explain(exc, data, file, schema, overrides) from None


def apply_overrides(data: dict, overrides: Sequence[str], file: Path | str = "<command line>") -> list[Override]:
    """Apply ``--set`` overrides in order (:func:`apply_override`); one that gives a block's
    ``type`` another value than it has replaces the block by one of the new type (the block's
    other keys are dropped, except those earlier overrides set). Returns them as applied."""
    applied: list[Override] = []
    for override in overrides:
        parts = tuple(override.partition("=")[0].split("."))
        block = _node(data, parts[:-1]) if parts[-1] == "type" and len(parts) > 1 else None
        old_type = block.get("type") if isinstance(block, dict) else None
        apply_override(data, override, file)
        replaced = isinstance(block, dict) and old_type is not None and block.get("type") != old_type
        if replaced:
            assert isinstance(block, dict)
            depth = len(parts) - 1
            given = {o.key[depth] for o in applied if len(o.key) > depth and o.key[:depth] == parts[:-1]}
            kept = {key: block[key] for key in given if key in block and key != "type"}
            new_type = block["type"]
            block.clear()
            block.update({"type": new_type, **kept})
        applied.append(Override(override, parts, replaced))
    return applied


def named_by_override(exc: ConfigError, file: Path | str, overrides: Sequence[str]) -> ConfigError:
    """``exc``, a ``{file}: KEY: ...`` error found when the experiment is built (a list length, a
    link name, the robot), naming the ``--set`` that set KEY or a key above it instead of the file
    (the last such ``--set``); else ``exc`` itself."""
    text, prefix = str(exc), f"{file}: "
    if not text.startswith(prefix):
        return exc
    rest = text[len(prefix) :]
    key = rest.split(": ", 1)[0]
    if not key or " " in key:
        return exc
    keys = tuple(key.split("."))
    for override in reversed(overrides):
        parts = tuple(override.partition("=")[0].split("."))
        if keys[: len(parts)] == parts:
            return ConfigError(f"{Override(override, parts).shown()}: {rest}", exc.details)
    return exc


def _node(data: Any, parts: Sequence[str]) -> Any:
    """What the dotted key ``parts`` names in ``data`` (list items by index), or None."""
    node = data
    for part in parts:
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    return node


class _StrictLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """YAML's safe loader that refuses a key given twice in one mapping (YAML itself keeps the last).

    On libyaml's parser where PyYAML has it: 100 times faster than the Python one, and it stops
    at 1000 levels of nesting at once (the Python parser recurses until a RecursionError, 3 s
    for 2000 levels)."""

    def construct_mapping(self, node, deep=False):
        seen: dict = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue  # the safe loader's own error follows
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"key {key!r} is given twice (line {seen[key]} and line {key_node.start_mark.line + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


#: libyaml's nesting limit (YAML_MAX_NESTING_LEVEL)
_MAX_DEPTH = 1000


def parse_yaml(text: str, where: str) -> Any:
    """YAML text as data, every problem one ConfigError naming ``where``: invalid YAML, a key
    given twice, nesting too deep, a number with more digits than Python reads."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(exc):  # libyaml's limit
            raise ConfigError(f"{where}: nested too deeply to read (more than {_MAX_DEPTH} levels)") from None
        raise ConfigError(f"{where}: not valid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply to read") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ConfigError(f"{where}: {exc}") from None


def read_yaml(file: Path) -> Any:
    """A YAML file as data (:func:`parse_yaml`); a file that is not UTF-8 text or cannot be read
    is one ConfigError naming it."""
    try:
        text = Path(file).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{file}: not UTF-8 text (byte {exc.start}): a config is a YAML text file") from None
    except OSError as exc:
        raise ConfigError(f"{file}: cannot be read: {exc.strerror or exc}") from None
    return parse_yaml(text, str(file))


def apply_override(data: dict, override: str, file: Path | str = "<command line>") -> None:
    """Set ``a.b.c=value`` in nested ``data`` (list items by index: ``events.0.mass_kg=1``);
    the value is parsed as YAML."""
    key, sep, text = override.partition("=")
    if not sep or not key:
        raise ConfigError(f"{file}: --set {override!r}: expected KEY=VALUE, e.g. controller.kp=150")
    value = parse_yaml(text, f"{file}: --set {override[:80]!r}")
    set_key(data, key, value, file)


def set_key(data: dict, key: str, value: Any, file: Path | str = "<command line>") -> None:
    """Set the dotted ``key`` (as ``--set`` takes it) to ``value`` in nested ``data``."""
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        node = _child(node, part, parts[: i + 1], file, create=True)
    last = parts[-1]
    if isinstance(node, list):
        index = _list_index(node, last, key, file)
        node[index] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError(f"{file}: --set {key}: {'.'.join(parts[:-1])} is not a mapping or list")


def format_override(key: str, value: Any) -> str:
    """``KEY=VALUE`` that :func:`apply_override` reads back as exactly ``value`` (YAML text)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9).strip()
    return f"{key}={text.removesuffix('...').strip()}"


def read_config_data(path: str | Path, shipped: str = "*.yaml") -> tuple[dict, Path]:
    """The merged data (``extends:`` applied, not validated) of a config file or shipped name."""
    file = find_config(path, shipped)
    return _read_with_extends(file, ()), file


def _child(node, part, path, file, create):
    if isinstance(node, list):
        return node[_list_index(node, part, ".".join(path), file)]
    if not isinstance(node, dict):
        raise ConfigError(f"{file}: --set {'.'.join(path)}: {'.'.join(path[:-1])} is not a mapping or list")
    if part not in node or node[part] is None:
        node[part] = {}
    return node[part]


def _list_index(node: list, part: str, key: str, file) -> int:
    try:
        index = int(part)
        node[index]
    except (ValueError, IndexError):
        raise ConfigError(f"{file}: --set {key}: {part!r} is not an index of a list of {len(node)} items") from None
    return index


#: prefixes of the shipped files that are not experiments (``tarek identify``, ``tarek sweep``)
OTHER_KINDS = ("identify_", "sweep_")


def shipped_names(pattern: str = "*.yaml") -> list[str]:
    """Names of the shipped configs matching ``pattern``; the default lists the experiments."""
    names = sorted(p.stem for p in CONFIG_DIR.glob(pattern))
    return [n for n in names if not n.startswith(OTHER_KINDS)] if pattern == "*.yaml" else names


def _config_file(name: str | Path, first: Path) -> Path | None:
    """``first`` if it is a file, else the shipped config ``name`` (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``)."""
    for candidate in (first, CONFIG_DIR / name, CONFIG_DIR / f"{name}.yaml"):
        try:
            if candidate.is_file():
                return candidate.resolve()
        except (OSError, ValueError):  # a name too long for the file system, or with a NUL byte
            continue
    return None


def find_config(path: str | Path, shipped: str = "*.yaml") -> Path:
    """A config file, or the shipped config ``path`` names; the not-found error lists the shipped names."""
    found = _config_file(path, Path(path))
    if found is not None:
        return found
    names = ", ".join(shipped_names(shipped))
    raise ConfigError(f"config file not found: {str(path)!r}; shipped configs: {names}")


def _read_with_extends(file: Path, chain: tuple[Path, ...]) -> dict:
    if file in chain:
        raise ConfigError(f"{file}: extends: circular chain {' -> '.join(str(p) for p in (*chain, file))}")
    data = read_yaml(file)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: the top level must be a mapping of keys, got {type(data).__name__}")
    if chain:  # an extended file: its relative robot path is its own, not the extending file's
        _anchor_robot(data, file.parent)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"{file}: extends: must be the path of another config file, got {parent!r}")
    parent_file = _extended(file, parent)
    return _merge(_read_with_extends(parent_file, (*chain, file)), data)


def _anchor_robot(data: dict, folder: Path) -> None:
    """Make a relative ``robot:`` URDF path that names a file in ``folder`` absolute, so that it
    keeps meaning that file when another config in another folder extends this one (names of
    example-robot-data and paths that only the shipped files resolve are left as they are)."""
    robot = data.get("robot")
    if not isinstance(robot, str) or Path(robot).is_absolute():
        return
    try:
        candidate = folder / robot
        if candidate.is_file():
            data["robot"] = str(candidate.resolve())
    except (OSError, ValueError):  # not a path the file system takes: validation will say what it is
        return


def _extended(file: Path, parent: str) -> Path:
    """What ``extends: parent`` in ``file`` names: a path relative to the file, else a shipped
    config (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``), as ``tarek run`` finds them."""
    found = _config_file(parent, file.parent / parent)
    if found is not None:
        return found
    raise ConfigError(
        f"{file}: extends: file not found: {parent} (a path relative to this file, or a shipped "
        f"config: {', '.join(shipped_names())})"
    )


def _merge(base: dict, update: dict) -> dict:
    out = dict(base)
    for key, value in update.items():
        old = out.get(key)
        if isinstance(value, dict) and isinstance(old, dict) and value.get("type", old.get("type")) == old.get("type"):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out
