"""Record the SMC and SMFC gain designs of the shipped configs (tests/test_design_batch.py).

Run once with the implementation being replaced: ``python tests/reference/record_designs.py``.
For every shipped experiment config whose controller designs its gains from bounds (and the
``gains: auto`` cases of :data:`AUTO`, which design twice), ``designs.json`` keeps every number
the design returns (``bounds``) and the rate it needs (``required_rate_hz``), computed afresh
(the memo is bypassed) with the config's full duration.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

from tarek.config import load_config, shipped_names
from tarek.config.build import build_pipeline, load_robot

HERE = Path(__file__).parent
CONFIGS = Path(__file__).parents[2] / "configs"
#: ``gains: auto`` cases: a name and the config's text (``{configs}`` is the shipped folder)
AUTO = {
    "auto_ch7_smfc": "extends: {configs}/ch7_pid_test1.yaml\ncontrol_rate_hz: 10000\nplant_step_s: 1.0e-4\n"
    "controller:\n  type: smfc\n  gains: auto\n  bounds: {{mass_error_kg: {{link1: 0.88, link2: 0.76}}}}\n",
    "auto_ch7_smc": "extends: {configs}/ch7_pid_test1.yaml\ncontrol_rate_hz: 10000\nplant_step_s: 1.0e-4\n"
    "controller:\n  type: smc\n  gains: auto\n  k: [120, 70]\n"
    "  bounds: {{mass_error_kg: {{link1: 0.88, link2: 0.76}}}}\n",
}


@contextmanager
def fresh_designs(times: list[float] | None = None):
    """Within it, the controllers compute their gains instead of reading them from the memo
    (the wall time of each design is appended to ``times``)."""

    def compute(design, *args):
        start = time.perf_counter()
        gains = design(*args)
        if times is not None:
            times.append(time.perf_counter() - start)
        return gains

    with mock.patch("tarek.control.smc.stored_gains", compute), mock.patch("tarek.control.smfc.stored_gains", compute):
        yield


def design(path: Path) -> dict | None:
    """The design numbers of the config at ``path`` (None: its controller designs nothing)."""
    config, file = load_config(path)
    times: list[float] = []
    with fresh_designs(times):
        pipeline, _ = build_pipeline(config, file, load_robot(config, file))
    details = pipeline.controller.describe()
    if details.get("gains") != "computed":
        return None
    return {"bounds": details["bounds"], "required_rate_hz": details["required_rate_hz"], "design_s": sum(times)}


def cases(folder: Path) -> dict[str, Path]:
    """Every case's config file: the shipped experiments, then :data:`AUTO` written into ``folder``."""
    paths = {name: CONFIGS / f"{name}.yaml" for name in shipped_names()}
    for name, text in AUTO.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(text.format(configs=CONFIGS))
    return paths


def main(names: list[str]) -> None:
    out = HERE / "designs.json"
    designs = json.loads(out.read_text()) if out.exists() else {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in cases(Path(tmp)).items():
            if names and name not in names:
                continue
            numbers = design(path)
            if numbers is None:
                continue
            print(f"{name}: designed in {numbers.pop('design_s'):.3f} s", flush=True)
            designs[name] = numbers
    out.write_text(json.dumps(designs, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
