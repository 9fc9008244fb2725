"""Generate ``docs/identification-configuration.md`` from the identification config's schema.

Run ``python -m tarek.identification.docs > docs/identification-configuration.md``; a test fails
when the committed file differs from what this prints.
"""

from __future__ import annotations

from tarek.config.docs import reference
from tarek.identification.config import IdentificationConfig

__all__ = ["markdown"]


def markdown() -> str:
    lines = [
        "# Identification configuration reference",
        "",
        "Generated from the schema in `tarek/identification/config.py` by "
        "`python -m tarek.identification.docs`; do not edit by hand.",
        "",
        "`tarek identify CONFIG.yaml` reads one YAML file with these keys (not an experiment config:",
        "[configuration.md](configuration.md)). `extends:` and `--set KEY=VALUE` work as for experiment",
        "configs; unknown keys, wrong types and impossible values are errors naming the file and key.",
        "Angles are in degrees, everything else SI. The guide: [identification.md](identification.md).",
        "",
    ]
    return "\n".join(lines + reference(IdentificationConfig)) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
