"""Config errors that explain: one line naming the file, the key a user wrote and what is
allowed there (the keys of the schema class at that place, the types of a union), and how many
more problems there are; the list of every problem is the error's details.

An unknown key or type gets a did-you-mean (:func:`difflib.get_close_matches` against what is
allowed at that place). An unknown key that is a misspelling of a required key that is missing
(``kdd:`` for ``kd:``) is one problem, shown where the missing key's was: the typo is the cause,
the missing key its consequence. A problem at or below a key that a ``--set`` set (or inside a
block whose ``type`` a ``--set`` changed, which replaced the block) names the ``--set`` instead of
the file (:class:`Override`).
"""

from __future__ import annotations

import difflib
import re
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from tarek.errors import ConfigError

__all__ = ["explain", "Override"]


@dataclass(frozen=True)
class Override:
    """A ``--set KEY=VALUE`` as applied: its text, its key's parts, and whether it changed the
    ``type`` of a block and so replaced the block (the file's keys of that block are dropped)."""

    text: str
    key: tuple[str, ...]
    replaced: bool = False

    def shown(self) -> str:
        return f"--set {self.text if len(self.text) <= SHOWN else self.text[: SHOWN - 3] + '...'}"


def explain(
    exc: ValidationError, data: dict, file, schema: type[BaseModel], overrides: Sequence[Override] = ()
) -> ConfigError:
    """The error of a failed validation of ``data`` (read from ``file``, then changed by
    ``overrides``) against ``schema``: its message is the first problem and how many more there
    are, its details every problem."""
    problems: list[dict] = []
    for error in exc.errors():
        is_value_error = error["type"] == "value_error"
        keys = tuple(_walk(error["loc"], data, keep_missing_last=not is_value_error)[0])
        message = error["msg"].removeprefix("Value error, ")
        close: list[str] = []
        if error["type"] == "extra_forbidden":
            allowed = _allowed_keys(error["loc"], data, schema)
            close = difflib.get_close_matches(keys[-1], allowed, n=2) if keys and allowed else []
            message = f"unknown key; allowed keys here: {', '.join(allowed)}" if allowed else "unknown key"
        elif error["type"] == "missing":
            message = "required key is missing"
        elif error["type"] == "union_tag_invalid":
            tags = re.findall(r"'([^']*)'", error["ctx"]["expected_tags"])
            close = difflib.get_close_matches(str(error["input"].get("type")), tags, n=2)
            message = f"unknown type {error['input'].get('type')!r}; allowed: {error['ctx']['expected_tags']}"
            close = [repr(c) for c in close]
        elif error["type"] == "union_tag_not_found":
            message = f"needs a 'type' key; allowed: {error['ctx']['discriminator']}"
        elif "input" in error and not isinstance(error["input"], dict) and not is_value_error:
            message = f"{message} (got {_shown(error['input'])})"
        tag_error = error["type"].startswith("union_tag")
        problems.append({"kind": error["type"], "keys": keys, "message": message, "close": close, "tag": tag_error})
    _fold_misspellings(problems)
    lines, heads = [], []
    for problem in problems:
        origin = _origin(problem["keys"], problem["tag"], overrides)
        path = ".".join(problem["keys"])
        message = problem["message"]
        if problem["kind"] == "missing" and origin is not None and origin.replaced:
            block = ".".join(origin.key[:-1])
            message += f" (the --set replaced {block} with a block of the new type: add --set {path}=VALUE)"
        line = f"{path}: {message}" if path else message
        if origin is not None:
            line = f"{origin.shown()}: {line}"
        if line not in lines:
            lines.append(line)
            heads.append(line if origin is not None else f"{file}: {line}")
    more = len(lines) - 1
    if not more:
        return ConfigError(heads[0])
    return ConfigError(f"{heads[0]}; {more} more problem{'s' * (more > 1)}", details=lines)


def _fold_misspellings(problems: list[dict]) -> None:
    """Say did-you-mean, and make an unknown key that misspells a missing required key beside it
    one problem, in the missing key's place (in place)."""
    for unknown in [p for p in problems if p["kind"] == "extra_forbidden" and p["close"]]:
        meant = [
            p
            for p in problems
            if p["kind"] == "missing" and p["keys"][:-1] == unknown["keys"][:-1] and p["keys"][-1] in unknown["close"]
        ]
        spelled = " or ".join(unknown["close"])
        if meant:
            names = " or ".join(p["keys"][-1] for p in meant)
            unknown["message"] += f"; did you mean {names}? ({names.replace(' or ', ' and ')}: required, missing)"
            gone = {id(p) for p in meant}
            first = min(i for i, p in enumerate(problems) if id(p) in gone)
            kept = [p for i, p in enumerate(problems) if id(p) not in gone and p is not unknown or i == first]
            problems[:] = [unknown if id(p) in gone else p for p in kept]
        else:
            unknown["message"] += f"; did you mean {spelled}?"
    for tag in (p for p in problems if p["kind"] == "union_tag_invalid" and p["close"]):
        tag["message"] += f"; did you mean {' or '.join(tag['close'])}?"


def _origin(keys: tuple[str, ...], tag_error: bool, overrides: Sequence[Override]) -> Override | None:
    """The last ``--set`` that made the problem at ``keys``: one that set that key or one above it,
    one that changed the type of the block holding it, or (a problem with the block's type) one
    that set the block's type."""
    for override in reversed(overrides):
        key = override.key
        if keys[: len(key)] == key:
            return override
        if (
            key[-1] == "type"
            and keys[: len(key) - 1] == key[:-1]
            and (override.replaced or (tag_error and len(keys) == len(key) - 1))
        ):
            return override
    return None


#: characters of a wrong value that a message shows
SHOWN = 80


def _shown(value: Any) -> str:
    """``repr(value)``, cut to :data:`SHOWN` characters (a 100 000-character string, 990 nested lists)."""
    try:
        text = repr(value)
    except RecursionError:
        text = "a value nested too deeply to show"
    return text if len(text) <= SHOWN else f"{text[: SHOWN - 20]}...{text[-16:]} ({len(text)} characters)"


def _walk(loc, data, keep_missing_last: bool = True):
    """Follow an error location through ``data``: the keys a user wrote and the node
    reached. Pydantic inserts union member labels (``pid``, ``float``, ...) in the
    location; they are skipped."""
    node, keys = data, []
    for i, part in enumerate(loc):
        if isinstance(node, dict):
            if part in node:
                keys.append(str(part))
                node = node[part]
            elif keep_missing_last and i == len(loc) - 1 and not isinstance(part, int):  # not a one-item list's index
                keys.append(str(part))
                node = None
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            keys.append(str(part))
            node = node[part]
        else:
            break
    return keys, node


def _allowed_keys(loc, data, schema: type[BaseModel]) -> list[str]:
    """Keys allowed beside the unknown key at ``loc``: those of the schema class there."""
    keys = _walk(loc, data)[0][:-1]
    annotation: Any = schema
    node: Any = data
    for key in keys:
        model = _resolve_model(annotation, node)
        node = node[int(key)] if isinstance(node, list) else node.get(key) if isinstance(node, dict) else None
        field = model.model_fields.get(key) if model is not None else None
        annotation = field.annotation if field is not None else annotation if key.isdigit() else None
    model = _resolve_model(annotation, node)
    return sorted(f.alias or name for name, f in model.model_fields.items()) if model else []


def _resolve_model(annotation, node):
    """The schema class among those in ``annotation`` that validates the mapping ``node``."""
    candidates = []
    stack = [annotation]
    while stack:
        a = stack.pop()
        if isinstance(a, type) and issubclass(a, BaseModel):
            candidates.append(a)
        elif a is not None:
            stack.extend(typing.get_args(a))
    if isinstance(node, dict) and "type" in node:
        for c in candidates:
            tag = c.model_fields.get("type")
            if tag is not None and node["type"] in typing.get_args(tag.annotation):
                return c
    return candidates[0] if len(candidates) == 1 else None
