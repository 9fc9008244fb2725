"""Generate ``docs/configuration.md`` from the config schema, so the docs cannot drift.

Run ``python -m tarek.config.docs > docs/configuration.md``; a test fails when the
committed file differs from what this prints.
"""

from __future__ import annotations

import inspect
import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from tarek.config import ExperimentConfig

__all__ = ["markdown", "reference", "unit_of"]


def _models_in(annotation) -> list[type[BaseModel]]:
    found, stack = [], [annotation]
    while stack:
        a = stack.pop(0)
        if isinstance(a, type) and issubclass(a, BaseModel):
            found.append(a)
        elif a is not None:
            stack.extend(typing.get_args(a))
    return found


def _type_name(field) -> str:
    if any(type(m).__name__ == "BeforeValidator" for m in field.metadata):
        return "per-joint number(s)"
    text = str(field.annotation).replace("typing.", "")
    for noise in ("tarek.config.", "<class '", "'>", "NoneType"):
        text = text.replace(noise, "null" if noise == "NoneType" else "")
    if "BeforeValidator" in text:
        text = ("urdf | " if "Literal['urdf']" in text else "") + "per-joint number(s) | null"
    if "Literal[" in text:
        text = text.replace("Literal[", "").rstrip("]").replace("'", "")
    return text.replace("|", "or")


def _default(field) -> str:
    if field.default is PydanticUndefined:
        return "**required**"
    value = field.default
    if isinstance(value, BaseModel):
        return "see below"
    return f"`{value!r}`".replace("None", "null")


def _table(model: type[BaseModel], prefix: str, sections: list) -> list[str]:
    rows = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for name, field in model.model_fields.items():
        key = f"{prefix}{field.alias or name}"
        unit = (field.json_schema_extra or {}).get("unit", "") if isinstance(field.json_schema_extra, dict) else ""
        nested = _models_in(field.annotation)
        kind = _type_name(field)
        if nested:
            tagged = [m for m in nested if "type" in m.model_fields]
            if tagged:
                kind = "one of: " + ", ".join(
                    f"`{typing.get_args(m.model_fields['type'].annotation)[0]}`" for m in tagged
                )
            else:
                kind = "mapping"
            for m in nested:
                sections.append((key, m))
        rows.append(f"| `{key}` | {kind} | {unit} | {_default(field)} | {field.description or ''} |")
    return rows


def unit_of(key: str) -> str:
    """The unit of a dotted ``--set`` key (``plant.link_masses_kg.link2`` -> ``kg``); '' when it has none."""
    models: list[type[BaseModel]] = [ExperimentConfig]
    unit = ""
    for part in key.split("."):
        if part.isdigit():  # a list index
            continue
        field = next((f for m in models for name, f in m.model_fields.items() if (f.alias or name) == part), None)
        if field is None:  # a key of a mapping (a link name): the mapping's unit
            return unit
        extra = field.json_schema_extra
        unit = str(extra.get("unit", "")) if isinstance(extra, dict) else ""
        models = _models_in(field.annotation)
    return unit


def markdown() -> str:
    lines = [
        "# Configuration reference",
        "",
        "Generated from the schema in `tarek/config/schema.py` (the blocks' specs beside them) by "
        "`python -m tarek.config.docs`; do not edit by hand.",
        "",
        "An experiment is one YAML file. `extends: other.yaml` (relative to the file) merges the file onto",
        "another: mappings merge key by key (unless their `type` differs), everything else is replaced; a",
        "relative `robot:` path keeps naming the file beside the config that wrote it. `tarek run --set KEY=VALUE`",
        "overrides any key after that (`--set controller.kp=150`, `--set events.0.mass_kg=1.0`); a `--set`",
        "that changes a block's type (`--set trajectory.type=constant`) replaces the block, as `extends:`",
        "does: the old type's keys are dropped, those other `--set` give are kept. Unknown keys (with a",
        "did-you-mean; a misspelt required key is one problem, not also a missing one), wrong types, missing",
        "required keys and impossible values are errors naming the file (or the `--set` that caused them) and key.",
        "A per-joint value is a number (every joint) or a list with one number per joint.",
        "",
        "The identification config of `tarek identify` has its own reference: "
        "[identification-configuration.md](identification-configuration.md).",
        "",
    ]
    return "\n".join(lines + reference(ExperimentConfig)) + "\n"


def reference(schema: type[BaseModel]) -> list[str]:
    """The Markdown lines of a schema's keys: a top-level table, then one section per nested mapping."""
    lines = ["## Top level", ""]
    sections: list = []
    lines += _table(schema, "", sections)
    done = set()
    while sections:
        key, model = sections.pop(0)
        if (key, model) in done:
            continue
        done.add((key, model))
        tag = model.model_fields.get("type")
        title = f"`{key}`" + (f" with `type: {typing.get_args(tag.annotation)[0]}`" if tag else "")
        lines += ["", f"## {title}", ""]
        if model.__doc__:
            lines += [inspect.cleandoc(model.__doc__), ""]
        lines += _table(model, f"{key}.", sections)
    return lines


if __name__ == "__main__":
    print(markdown(), end="")
