"""Record the reference runs the compiled pipeline is checked against (tests/test_reference_runs.py).

Run once with the implementation being replaced: ``python tests/reference/record.py``. Each
shipped experiment config runs for at most 3 s (payload and disturbance events moved into
[1, 2] s so that both switches happen); ``<config>.npz`` keeps q (rad) at every control step
up to 1 kHz (every 10th step at 10 kHz) and ``summaries.json`` every summary metric.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from tarek.config import load_config, shipped_names
from tarek.config.build import build
from tarek.outputs.metrics import summarize

HERE = Path(__file__).parent
CONFIGS = Path(__file__).parents[2] / "configs"
MAX_DURATION = 3.0


def overrides(name: str) -> list[str]:
    """The --set overrides of the reference run of config ``name``."""
    config, _ = load_config(CONFIGS / f"{name}.yaml")
    sets = [f"duration={min(config.duration, MAX_DURATION)}"]
    for i, _event in enumerate(config.events):
        sets += [f"events.{i}.start_s=1.0", f"events.{i}.end_s=2.0"]
    return sets


def decimation(rate_hz: float) -> int:
    return max(1, int(round(rate_hz / 1000.0)))


def experiment_configs() -> list[str]:
    return shipped_names()


def main(names: list[str]) -> None:
    summaries_file = HERE / "summaries.json"
    summaries = json.loads(summaries_file.read_text()) if summaries_file.exists() else {}
    for name in names or experiment_configs():
        config, file = load_config(CONFIGS / f"{name}.yaml", overrides(name))
        experiment = build(config, file)
        result = experiment.run()
        summary = summarize(result, experiment)
        step = decimation(config.control_rate_hz)
        np.savez_compressed(HERE / f"{name}.npz", q=result.q[::step], step=step, steps=result.steps)
        summaries[name] = {"overrides": overrides(name), "summary": summary.to_dict()}
        print(f"{name}: {result.steps} steps, status {result.status}", flush=True)
    summaries_file.write_text(json.dumps(summaries, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
