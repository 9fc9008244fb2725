"""Run tarek's FMUs in the FMI reference tools and compare them with ``tarek run``.

    python tests/tools/reference_tools.py --fmusim PATH [--fmucheck PATH] [--configs ch7_smfc ...]

The tools are not part of tarek and are not built here: ``fmusim`` is Modelica's C simulator of
modelica/Reference-FMUs (v0.0.39, the last tag that has it), ``fmuCheck`` is
modelica-tools/FMUComplianceChecker (with FMI Library 2.0.3; it reads FMI 1 and 2 only). For
every config this exports the pipeline and plant FMUs (FMI 2 and 3) and runs:

- fmusim, co-simulation, with its defaults (the FMU's DefaultExperiment);
- fmusim, co-simulation, with the run's inputs as an input file (held over each control period:
  two rows at every sample) at the control period: the pipeline's torque (its inputs are the
  run's measurements) and the plant's q (its input is the run's torque) against ``tarek run``;
- fmusim, Model Exchange with CVODE (the plant), the same input: q against ``tarek run``, and
  without input (tau = 0, no input events) against fmusim's co-simulation of the same FMU;
- fmusim's save- and restore-state files (the plant);
- fmuCheck with its defaults and with ``-h`` the control period (FMI 2).

It prints a Markdown table and writes ``reference_tools.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from tarek.config.build import load_experiment
from tarek.fmu import build_fmu


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [name.strip().strip('"') for name in rows[0]]
    values = np.array([[float(x) for x in row] for row in rows[1:] if row], dtype=float).reshape(-1, len(names))
    return {name: values[:, i] for i, name in enumerate(names)}


def _held_input(path: Path, t: np.ndarray, names: list[str], values: np.ndarray) -> None:
    """An fmusim input file holding ``values[k]`` from ``t[k]`` to ``t[k + 1]`` (two rows at each
    sample: a discrete change of a continuous input)."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time", *names])
        for k in range(len(t) - 1):
            writer.writerow([repr(float(t[k])), *map(repr, values[k].tolist())])
            writer.writerow([repr(float(t[k + 1])), *map(repr, values[k].tolist())])


def _run(command: list[str], limit: float) -> dict:
    start = time.perf_counter()
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=limit)
    except subprocess.TimeoutExpired:
        return {"exit": "timeout", "seconds": limit, "message": f"no result within {limit:.0f} s"}
    text = (done.stdout + done.stderr).strip().splitlines()
    problems = [
        line for line in text if "error" in line.lower() or "fatal" in line.lower() or "warning" in line.lower()
    ]
    return {
        "exit": done.returncode,
        "seconds": round(time.perf_counter() - start, 2),
        "message": " | ".join(problems[:3]),
    }


def _compare(output: Path, t: np.ndarray, names: list[str], expected: np.ndarray, held: bool) -> float:
    """The largest |difference| of the output columns ``names`` at the instants ``t`` (the row
    fmusim records after the step that ends there) against ``expected``; ``held``: an output
    held from one sample to the next (the pipeline's torque), which fmusim records at the end of
    the step that computed it, so the row at t[k + 1] is expected[k]."""
    data = _read_csv(output)
    dt = t[1] - t[0]
    ratio = data["time"] / dt
    sample = np.rint(ratio).astype(int)  # fmusim's times and k * dt differ in the last bit
    on_grid = np.abs(ratio - sample) < 1e-6
    last = {k: i for i, k in enumerate(sample) if on_grid[i]}  # the last row at each instant (after an event)
    if held:  # the row at t[k + 1] is expected[k]
        t, expected = t[1:], expected[:-1]
    keys = np.rint(t / dt).astype(int)
    present = np.array([k in last for k in keys])
    if present.mean() < 0.99:
        raise ValueError(f"{output}: only {present.sum()} of the {len(t)} instants were recorded")
    got = np.column_stack([data[name][[last[k] for k in keys[present]]] for name in names])
    return float(np.abs(got - expected[present]).max())


def check(config: str, fmusim: str, fmucheck: str | None, folder: Path, limit: float) -> list[dict]:
    experiment = load_experiment(config)
    run = experiment.run()
    n, dt = experiment.plant.n, experiment.pipeline.dt
    t = run.t
    rows = []
    measured = ["q_meas"] + (["v_meas"] if experiment.pipeline.estimator is None else [])
    for plant in (False, True):
        for version in (2, 3):
            what = f"{config} {'plant' if plant else 'pipeline'} FMI {version}"
            fmu = build_fmu(
                experiment,
                folder / f"{config}-{'plant' if plant else 'pipeline'}-{version}.fmu",
                plant=plant,
                fmi_version=version,
            )
            row: dict = {"fmu": what}
            out = folder / "out.csv"
            row["fmusim cs defaults"] = _run(
                [fmusim, "--interface-type", "cs", "--output-file", str(out), str(fmu)], limit
            )
            inputs = folder / "input.csv"
            if plant:
                names_in, values_in = [f"tau[{i + 1}]" for i in range(n)], run.tau
                names_out, expected = [f"q[{i + 1}]" for i in range(n)], run.q
            else:
                names_in = [f"{s}[{i + 1}]" for s in measured for i in range(n)]
                values_in = np.hstack([run.q_meas] + ([run.v_meas] if "v_meas" in measured else []))
                names_out, expected = [f"tau[{i + 1}]" for i in range(n)], run.tau
            _held_input(inputs, t, names_in, values_in)
            stop = repr(float(t[-1]))
            common = ["--input-file", str(inputs), "--output-interval", repr(dt), "--stop-time", stop]
            result = _run([fmusim, "--interface-type", "cs", *common, "--output-file", str(out), str(fmu)], limit)
            if result["exit"] == 0:
                result["max |diff| vs tarek run"] = _compare(out, t, names_out, expected, not plant)
            row["fmusim cs, the run's inputs"] = result
            if plant:
                me = [fmusim, "--interface-type", "me", "--solver", "cvode", "--tolerance", "1e-10", *common]
                result = _run([*me, "--output-file", str(out), str(fmu)], limit)
                if result["exit"] == 0:
                    result["max |diff| vs tarek run"] = _compare(out, t, names_out, expected, False)
                row["fmusim me cvode, the run's inputs"] = result
                # the same without input events (tau = 0 for 0.5 s): Model Exchange against co-simulation
                free = ["--output-interval", repr(dt), "--stop-time", "0.5"]
                cs_out, me_out = folder / "free_cs.csv", folder / "free_me.csv"
                cs_run = _run([fmusim, "--interface-type", "cs", *free, "--output-file", str(cs_out), str(fmu)], limit)
                result = _run([*me[:7], *free, "--output-file", str(me_out), str(fmu)], limit)
                if result["exit"] == 0 and cs_run["exit"] == 0:
                    reference = _read_csv(cs_out)
                    states = np.column_stack([reference[name] for name in names_out])
                    result["max |diff| vs tarek run"] = _compare(me_out, reference["time"], names_out, states, False)
                row["fmusim me cvode vs cs, tau = 0, 0.5 s"] = result
                state = folder / "state.bin"
                saved = _run(
                    [
                        fmusim,
                        "--interface-type",
                        "cs",
                        "--stop-time",
                        "0.5",
                        "--final-fmu-state-file",
                        str(state),
                        "--output-file",
                        str(out),
                        str(fmu),
                    ],
                    limit,
                )
                restored = _run(
                    [
                        fmusim,
                        "--interface-type",
                        "cs",
                        "--start-time",
                        "0.5",
                        "--stop-time",
                        "1.0",
                        "--initial-fmu-state-file",
                        str(state),
                        "--output-file",
                        str(out),
                        str(fmu),
                    ],
                    limit,
                )
                row["fmusim state files"] = {"save": saved, "restore": restored}
            if fmucheck and version == 2:
                check_folder = Path(tempfile.mkdtemp(dir=folder))
                base = [fmucheck, "-t", str(check_folder), "-o", str(out)]
                row["fmuCheck defaults"] = _run([*base, str(fmu)], limit)
                row[f"fmuCheck -h {dt:g}"] = _run([*base, "-h", repr(dt), str(fmu)], limit)
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def _cell(result: dict) -> str:
    if "save" in result:
        return f"save {_cell(result['save'])}; restore {_cell(result['restore'])}"
    text = "ok" if result["exit"] == 0 else f"exit {result['exit']}"
    if "max |diff| vs tarek run" in result:
        text += f", max Δ {result['max |diff| vs tarek run']:.1e}"
    if result["exit"] != 0 and result["message"]:
        text += f" ({result['message'][:80]})"
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmusim", required=True, help="an fmusim executable (Reference-FMUs v0.0.39)")
    parser.add_argument("--fmucheck", help="an fmuCheck executable (FMUComplianceChecker)")
    parser.add_argument("--configs", nargs="+", default=["ch7_smfc", "ch9_tarek", "ur5_smfc", "ch7_smc_payload"])
    parser.add_argument("--out", type=Path, default=Path("reference_tools"))
    parser.add_argument("--time-limit", type=float, default=600.0, help="seconds per tool run")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [
        row for config in args.configs for row in check(config, args.fmusim, args.fmucheck, args.out, args.time_limit)
    ]
    (args.out / "reference_tools.json").write_text(json.dumps(rows, indent=1))
    columns = sorted(
        {key for row in rows for key in row if key != "fmu"},
        key=lambda k: list(rows[-1]).index(k) if k in rows[-1] else 0,
    )
    print("| FMU | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for row in rows:
        print(f"| {row['fmu']} | " + " | ".join(_cell(row[c]) if c in row else "—" for c in columns) + " |")


if __name__ == "__main__":
    main()
