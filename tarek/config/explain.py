"""Config errors that explain: one line naming the file, the key a user wrote and what is
allowed there (the keys of the schema class at that place, the types of a union), and how many
more problems there are; the list of every problem is the error's details."""

from __future__ import annotations

import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from tarek.errors import ConfigError

__all__ = ["explain"]


def explain(exc: ValidationError, data: dict, file, schema: type[BaseModel]) -> ConfigError:
    """The error of a failed validation of ``data`` (read from ``file``) against ``schema``: its
    message is the first problem and how many more there are, its details every problem."""
    lines = []
    for error in exc.errors():
        is_value_error = error["type"] == "value_error"
        path = ".".join(_walk(error["loc"], data, keep_missing_last=not is_value_error)[0])
        message = error["msg"].removeprefix("Value error, ")
        if error["type"] == "extra_forbidden":
            allowed = _allowed_keys(error["loc"], data, schema)
            message = f"unknown key; allowed keys here: {', '.join(allowed)}" if allowed else "unknown key"
        elif error["type"] == "missing":
            message = "required key is missing"
        elif error["type"] == "union_tag_invalid":
            message = f"unknown type {error['input'].get('type')!r}; allowed: {error['ctx']['expected_tags']}"
        elif error["type"] == "union_tag_not_found":
            message = f"needs a 'type' key; allowed: {error['ctx']['discriminator']}"
        elif "input" in error and not isinstance(error["input"], dict) and not is_value_error:
            message = f"{message} (got {_shown(error['input'])})"
        lines.append(f"{path}: {message}" if path else message)
    unique = list(dict.fromkeys(lines))
    more = len(unique) - 1
    if not more:
        return ConfigError(f"{file}: {unique[0]}")
    return ConfigError(f"{file}: {unique[0]}; {more} more problem{'s' * (more > 1)}", details=unique)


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
            elif keep_missing_last and i == len(loc) - 1:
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
