"""What a sweep leaves beside ``runs.parquet``: ``sweep.json`` and plots.

``sweep.json`` holds the resolved sweep, the run counts, the wall time, runs per second, and the
percentiles (5, 50, 95, max) of the error and torque metrics over the runs that ended ok, for all
of them and per value of every grid key (``experiment`` included), and for sliding controllers
the share of runs whose surfaces, once reached, stayed inside the boundary layer |s_i| <= n_i
(then |e_i| tends to at most n_i / lambda_i). Plots: each of these metrics
against each varied key (scatter, one colour per experiment; a heatmap of the median for a
two-key grid) and their histograms.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tarek.sweep.runner import SweepOutcome
from tarek.sweep.spec import Sweep
from tarek.sweep.table import columns_of

__all__ = ["summary_of", "write_report", "key_metrics", "format_report"]

_PERCENTILES = (5, 50, 95)


def key_metrics(columns: list[str]) -> list[str]:
    """The error and torque metrics among ``columns`` (the ones a sweep is usually about)."""
    return [
        c
        for c in columns
        if re.match(r"(max_abs|rms)_(position|velocity)_error|max_abs_torque|base_parameter_relative_error", c)
    ]


def _stats(values: np.ndarray) -> dict:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {"n": 0}
    p = np.percentile(values, _PERCENTILES)
    return {
        "n": int(values.size),
        **{f"p{q}": float(x) for q, x in zip(_PERCENTILES, p, strict=True)},
        "max": float(values.max()),
    }


def summary_of(sweep: Sweep, outcome: SweepOutcome, previous_sessions: Sequence[dict] = ()) -> dict:
    """``sweep.json``: ``wall_time_s`` and ``runs_per_s`` are over every session that ran runs
    (``sessions``: this call's after those of an earlier, resumed ``sweep.json``); ``workers``,
    ``scheduler`` and ``libraries_built`` are the last session's."""
    rows = [outcome.rows[k] for k in sorted(outcome.rows)]
    columns = columns_of(outcome.rows, sweep)
    metrics = key_metrics(columns)
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    ok = [row for row in rows if row["status"] == "ok"]

    def column(subset, name):
        return np.array([float(r.get(name, math.nan)) for r in subset], dtype=float)

    percentiles = {name: {"all": _stats(column(ok, name))} for name in metrics}
    layer = {"all": _inside_layer(ok)}
    for key in sweep.grid_keys:
        values = list(dict.fromkeys(_label(r[key]) for r in rows if key in r))
        groups = {v: [r for r in ok if _label(r.get(key)) == v] for v in values}
        for name in metrics:
            percentiles[name][key] = {v: _stats(column(group, name)) for v, group in groups.items()}
        layer[key] = {v: _inside_layer(group) for v, group in groups.items()}
    failures: dict[tuple[str, str], list[int]] = {}  # the runs of each (status, message) that is not ok
    for row in rows:
        if row["status"] != "ok":
            failures.setdefault((row["status"], str(row.get("message", ""))), []).append(row["run"])
    run_times = column(rows, "run_time_s")
    sim_times = column(rows, "wall_time_s")
    sessions = list(previous_sessions)
    if outcome.new_runs:
        sessions.append(
            {
                "runs": outcome.new_runs,
                "wall_time_s": outcome.wall_time_s,
                "runs_per_s": outcome.new_runs / outcome.wall_time_s,
                "workers": outcome.workers,
                "scheduler": outcome.scheduler,
                "client_build_time_s": outcome.build_time_s,
                "libraries_built": outcome.libraries,
                "interrupted": outcome.interrupted,
            }
        )
    wall = sum(x["wall_time_s"] for x in sessions)
    last = sessions[-1] if sessions else {}
    return {
        "sweep": sweep.resolved(),
        "identity": sweep.identity(),
        "runs": len(sweep.runs),
        "finished": len(rows),
        "complete": outcome.complete and len(rows) == len(sweep.runs),
        "status": statuses,
        "runs_this_session": outcome.new_runs,
        "kept_from_before": outcome.kept_runs,
        "wall_time_s": wall,
        "runs_per_s": sum(x["runs"] for x in sessions) / wall if wall > 0 else None,
        "workers": last.get("workers"),
        "scheduler": last.get("scheduler"),
        "libraries_built": last.get("libraries_built"),
        "sessions": sessions,
        "mean_run_time_s": _mean(run_times),
        "mean_simulation_time_s": _mean(sim_times),
        "percentiles": percentiles,
        "inside_boundary_layer": layer,
        "failures": [
            {"status": status, "message": message, "runs": len(runs), "first_run": runs[0]}
            for (status, message), runs in sorted(failures.items(), key=lambda item: -len(item[1]))
        ],
    }


def _inside_layer(rows: list[dict]) -> dict:
    """Among ``rows`` of sliding controllers: how many reached their layers and stayed inside."""
    sliding = [r for r in rows if "boundary_layer_n[1]" in r]
    inside = 0
    for r in sliding:
        joints = [k.removeprefix("boundary_layer_n") for k in r if k.startswith("boundary_layer_n[")]
        after = [r.get(f"max_abs_s_after_reaching{j}", math.nan) for j in joints]
        inside += all(a <= r[f"boundary_layer_n{j}"] for a, j in zip(after, joints, strict=True))  # NaN: never reached
    return {"runs": len(sliding), "inside": inside, "share": inside / len(sliding) if sliding else None}


def _mean(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else None


def _label(value) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def format_report(summary: dict, out: Path) -> str:
    """The terminal lines of a finished sweep."""
    statuses = ", ".join(f"{n} {s}" for s, n in summary["status"].items())
    lines = [f"{summary['finished']} of {summary['runs']} runs ({statuses})"]
    if summary["runs_this_session"]:
        this = summary["sessions"][-1]
        lines.append(
            f"{this['runs']} runs in {this['wall_time_s']:.1f} s on {this['workers']} workers: "
            f"{this['runs_per_s']:.1f} runs/s"
        )
    shown = [n for n in summary["percentiles"] if n.startswith(("max_abs_position_error", "max_abs_torque"))]
    # several experiments (different arms, controllers): each its own percentiles, not pooled
    per_experiment = summary["percentiles"][shown[0]].get("experiment", {}) if shown else {}
    groups = [(json.loads(v) if v.startswith('"') else v, v) for v in per_experiment] or [(None, None)]
    for experiment, label in groups:
        if experiment is not None:
            lines.append(f"{experiment}:")
        for name in shown:
            s = (
                summary["percentiles"][name]["all"]
                if label is None
                else summary["percentiles"][name]["experiment"][label]
            )
            if s["n"]:
                lines.append(
                    f"  {name:<32} p5 {s['p5']:.4g}  p50 {s['p50']:.4g}  p95 {s['p95']:.4g}  max {s['max']:.4g}"
                )
    for failure in summary.get("failures", [])[:3]:  # the most frequent reasons runs did not end ok
        runs = f"{failure['runs']} run{'s' if failure['runs'] > 1 else ''}, the first {failure['first_run']}"
        lines.append(f"  {failure['status']} ({runs}): {failure['message'][:200]}")
    if len(summary.get("failures", [])) > 3:
        lines.append(f"  ... {len(summary['failures']) - 3} other reasons: see sweep.json (failures)")
    lines.append(f"wrote {out}/runs.parquet, sweep.json")
    return "\n".join(lines)


def write_report(sweep: Sweep, outcome: SweepOutcome, out: Path, plots: bool = True) -> dict:
    previous: list[dict] = []
    path = out / "sweep.json"
    if path.exists():
        try:
            before = json.loads(path.read_text())
            previous = before.get("sessions", []) if before.get("identity") == sweep.identity() else []
        except (OSError, ValueError):
            previous = []
    summary = summary_of(sweep, outcome, previous)
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    if plots and outcome.rows:
        _plots(sweep, outcome.rows, out / "plots")
    return summary


def _unit(name: str) -> str:
    for suffix, unit in (("_deg_s", "deg/s"), ("_deg", "deg"), ("_nm", "N m"), ("_s", "s")):
        if re.sub(r"\[\d+\]$", "", name).endswith(suffix):
            return unit
    return "1"


def _axis_label(name: str) -> str:
    return f"{name} [{_unit(name)}]"


def _plots(sweep: Sweep, rows: dict[int, dict], folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    ok = [rows[k] for k in sorted(rows) if rows[k]["status"] == "ok"]
    metrics = key_metrics(columns_of(rows, sweep))
    if not ok or not metrics:
        return
    groups = list(sweep.experiments) if "experiment" in sweep.varied_keys else [None]
    by_group = {group: [r for r in ok if group is None or r["experiment"] == group] for group in groups}
    every = {name: np.array([row.get(name, math.nan) for row in ok], dtype=float) for name in metrics}
    wide = {name: _wide(values) for name, values in every.items()}

    for key in [k for k in sweep.varied_keys if k != "experiment"]:

        def scatter(ax, name, key=key):
            for group, rows_of_group in by_group.items():
                values = [(x, row.get(name)) for row in rows_of_group if isinstance(x := row.get(key), (int, float))]
                if values:
                    x, y = np.array(values, dtype=float).T
                    ax.scatter(x, y, s=6, alpha=0.6, label=group)
            ax.set_xlabel(f"{key} [{_key_unit(key)}]")
            ax.set_ylabel(_axis_label(name))
            if wide[name]:
                ax.set_yscale("log")
            ax.grid(alpha=0.3)

        _panels(
            plt, metrics, scatter, groups, f"{sweep.name}: metrics against {key}", folder / f"vs_{_file_name(key)}.png"
        )

    def histogram(ax, name):
        finite = every[name][np.isfinite(every[name])]
        bins = np.geomspace(finite.min(), finite.max(), 41) if wide[name] else 40
        for group, rows_of_group in by_group.items():
            y = np.array([row.get(name, math.nan) for row in rows_of_group], dtype=float)
            y = y[np.isfinite(y)]
            if y.size:
                ax.hist(y, bins=bins, alpha=0.5, label=group)
        if wide[name]:
            ax.set_xscale("log")
        ax.set_xlabel(_axis_label(name))
        ax.set_ylabel("runs [1]")

    _panels(
        plt, metrics, histogram, groups, f"{sweep.name}: histograms (runs that ended ok)", folder / "histograms.png"
    )

    numeric_grid = [k for k in sweep.spec.grid if all(isinstance(v, (int, float)) for v in sweep.spec.grid[k])]
    if len(numeric_grid) == 2:
        _heatmaps(sweep, ok, metrics, numeric_grid, groups, folder, plt)


def _panels(plt, metrics: list[str], draw, groups: list, title: str, path: Path) -> None:
    """One panel per metric (``draw(ax, name)``), three to a row, saved to ``path``."""
    cols = min(3, len(metrics))
    rows = math.ceil(len(metrics) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.5 * cols, 3.2 * rows), squeeze=False)
    for ax, name in zip(axes.flat, metrics, strict=False):  # more panels than metrics: the rest stay empty
        draw(ax, name)
    for ax in list(axes.flat)[len(metrics) :]:
        ax.axis("off")
    if groups != [None]:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle(title)
    _save(plt, fig, path)


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _wide(values: np.ndarray) -> bool:
    """Positive values spanning more than two decades: shown on a log scale."""
    values = values[np.isfinite(values)]
    return bool(values.size) and values.min() > 0 and values.max() > 100 * values.min()


def _heatmaps(sweep, ok, metrics, keys, groups, folder, plt) -> None:
    """The median of each metric over the 2-D grid, one panel per experiment and metric."""
    kx, ky = keys
    xs, ys = sweep.spec.grid[kx], sweep.spec.grid[ky]
    shown = [m for m in metrics if m.startswith(("max_abs_position_error", "max_abs_torque"))] or metrics[:2]
    fig, axes = plt.subplots(len(groups), len(shown), figsize=(4.2 * len(shown), 3.4 * len(groups)), squeeze=False)
    for i, group in enumerate(groups):
        rows = [r for r in ok if group is None or r["experiment"] == group]
        for j, name in enumerate(shown):
            grid = np.full((len(ys), len(xs)), np.nan)
            for a, x in enumerate(xs):
                for b, y in enumerate(ys):
                    v = [r.get(name, math.nan) for r in rows if r.get(kx) == x and r.get(ky) == y]
                    if v:
                        grid[b, a] = np.nanmedian(v)
            ax = axes[i, j]
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel(f"{kx} [{_key_unit(kx)}]")
            ax.set_ylabel(f"{ky} [{_key_unit(ky)}]")
            ax.set_title(f"{group + ': ' if group else ''}{name}", fontsize=8)
            fig.colorbar(image, ax=ax, label=f"median [{_unit(name)}]")
    _save(plt, fig, folder / "heatmap.png")


def _key_unit(key: str) -> str:
    """The unit of a config key from the schema (``docs/configuration.md``), '1' when it has none."""
    from tarek.config.docs import unit_of

    return unit_of(key) or "1"


def _file_name(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", key).strip("_")
