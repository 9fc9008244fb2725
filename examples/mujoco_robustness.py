"""tarek's controllers on tarek's plant and on MuJoCo's geared arm: the table and the figure of
docs/robustness.md ("A plant nobody here wrote").

Usage: python examples/mujoco_robustness.py [--out docs/figures/robustness_mujoco.png] [--duration S]

Each controller runs its shipped config twice, with the same pipeline: on tarek's plant
(``ch7_pid_test1``, ``ch7_smc``, ``ch7_smfc``, ``ch9_tarek``: the URDF's arm by tarek's RK4) and
on MuJoCo (``ch7_*_mujoco``, ``ch9_tarek_mujoco``: the geared MJCFs, with armature 0.12 /
0.05 kg m^2 and damping 0.5 / 0.2 N m s/rad that neither the URDF nor the controller's model
has). Printed: a Markdown table of the tracking error and torque per joint, and, for the sliding
mode controllers, the largest |s_i| / n_i after the surface is reached and the largest |e_i|
there against the boundary layer's bound n_i / lambda.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

CASES = [
    ("PID", "ch7_pid_test1", "ch7_pid_mujoco"),
    ("SMC", "ch7_smc", "ch7_smc_mujoco"),
    ("SMFC", "ch7_smfc", "ch7_smfc_mujoco"),
    ("TAREK", "ch9_tarek", "ch9_tarek_mujoco"),
]
ROOT = Path(__file__).resolve().parent.parent


def measure(config: str, overrides: list[str]) -> dict:
    """One run's numbers: errors (deg), torques (N m), the boundary layer's (when the controller has one)."""
    from tarek.config.build import load_experiment
    from tarek.outputs.run import run

    done = run(load_experiment(config, overrides))
    result, summary = done.result, done.summary.to_dict()
    e = np.rad2deg(result.q - result.q_ref)
    out = {
        "status": result.status,
        "t": result.t,
        "e": e,
        "tau": result.tau,
        "max_e": np.abs(e).max(axis=0),
        "rms_e": np.sqrt((e**2).mean(axis=0)),
        "max_tau": np.abs(result.tau).max(axis=0),
        "rms_tau": np.sqrt((result.tau**2).mean(axis=0)),
        "warnings": summary.get("warnings", []),
    }
    n = summary.get("boundary_layer_n")
    if n is not None and "s" in result.signals:
        lam = np.asarray(done.experiment.config.controller.lam, dtype=float)
        reached = result.t >= (summary.get("surface_reached_time_s") or 0.0)
        out["s_over_n"] = np.abs(result.signals["s"][reached]).max(axis=0) / np.asarray(n)
        out["max_e_inside"] = np.abs(e[reached]).max(axis=0)
        out["bound_deg"] = np.rad2deg(np.asarray(n) / lam)
    return out


def joints(values, digits: str = ".3g") -> str:
    return " / ".join(f"{v:{digits}}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "robustness_mujoco.png")
    parser.add_argument("--duration", type=float, default=None, help="shorter runs (default: the configs')")
    args = parser.parse_args()
    overrides = [] if args.duration is None else [f"duration={args.duration}"]
    runs = {label: (measure(own, overrides), measure(mj, overrides)) for label, own, mj in CASES}

    columns = ["max \\|e\\| (deg)", "rms e (deg)", "max \\|τ\\| (N m)", "rms τ (N m)", "max \\|s\\|/n"]
    print(f"| controller | plant | {' | '.join(columns)} | max \\|e\\| in the layer vs n/λ (deg) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, pair in runs.items():
        for plant, r in zip(("tarek (URDF)", "MuJoCo (geared)"), pair, strict=True):
            layer = (
                (joints(r["s_over_n"], ".2f"), f"{joints(r['max_e_inside'])} vs {joints(r['bound_deg'])}")
                if "s_over_n" in r
                else ("—", "—")
            )
            status = "" if r["status"] == "ok" else f" ({r['status']})"
            print(
                f"| {label} | {plant}{status} | {joints(r['max_e'])} | {joints(r['rms_e'])} | {joints(r['max_tau'])} | "
                f"{joints(r['rms_tau'])} | {layer[0]} | {layer[1]} |"
            )
    for label, (_, r) in runs.items():
        for warning in r["warnings"]:
            print(f"{label} on MuJoCo: {warning}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(len(runs), 2, figsize=(11, 2.4 * len(runs)), sharex=True, constrained_layout=True)
    for row, (label, (own, mj)) in zip(axes, runs.items(), strict=True):
        for j, color in enumerate(("tab:blue", "tab:orange")):
            row[0].plot(own["t"], own["e"][:, j], color=color, ls="--", lw=0.8, label=f"joint {j + 1}, tarek")
            row[0].plot(mj["t"], mj["e"][:, j], color=color, lw=1.0, label=f"joint {j + 1}, MuJoCo")
            row[1].plot(own["t"], own["tau"][:, j], color=color, ls="--", lw=0.8)
            row[1].plot(mj["t"], mj["tau"][:, j], color=color, lw=1.0)
        if "bound_deg" in mj:
            for bound in mj["bound_deg"]:
                row[0].axhline(bound, color="grey", lw=0.5, ls=":")
                row[0].axhline(-bound, color="grey", lw=0.5, ls=":")
        row[0].set_ylabel(f"{label}\ne (deg)")
        row[1].set_ylabel("τ (N m)")
    axes[0][0].legend(fontsize=7, ncol=2)
    axes[0][0].set_title("tracking error (dotted: n/λ)")
    axes[0][1].set_title("torque (dashed: tarek's plant, solid: MuJoCo's geared arm)")
    axes[-1][0].set_xlabel("t (s)")
    axes[-1][1].set_xlabel("t (s)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
