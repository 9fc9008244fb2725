"""What the filter estimates on every shipped config with an estimator, recorded to compare two
versions of the filter's algebra.

Usage:
    python benchmarks/ekf_estimates.py record OUT.npz [CONFIG ...] [--perturb-q0 RAD]
    python benchmarks/ekf_estimates.py compare OLD.npz NEW.npz [--until-s NAME=S ...]

``record`` runs each config over its full duration and stores q_hat, v_hat, theta_hat at every
control step and, from a replay of the run's measurements through ``Pipeline.step`` (the same
generated step), the filter's mean and the diagonal of P at the end; ``--perturb-q0`` moves the
plant's initial position by RAD (as ``tests/test_reference_runs.py`` does to show how much a run
amplifies rounding) and records the signals only. ``compare`` prints, per
config and signal, the largest deviation relative to the signal's scale (max |new - old| /
max |old|, per column), over the whole run or up to ``--until-s`` seconds.
"""

from __future__ import annotations

import argparse

import numpy as np

from tarek.config.build import load_experiment

CONFIGS = [
    "ch9_tarek",
    "ch9_tarek_noise",
    "ch9_tarek_exciting",
    "ch9_tarek_mujoco",
    "panda_tarek",
    "panda_tarek_consistent",
]
SIGNALS = ("q_hat", "v_hat", "theta_hat")


def record(config: str, perturb_q0: float = 0.0) -> dict[str, np.ndarray]:
    experiment = load_experiment(config)
    if perturb_q0:
        from tarek.simulation.simulate import simulate

        c = experiment.config
        result = simulate(
            experiment.plant,
            experiment.pipeline,
            c.duration,
            q0=experiment.pipeline.trajectory(0.0)[0] + perturb_q0,
            seed=c.seed,
            position_noise=np.deg2rad(c.measurement.position_noise_deg),
            velocity_noise=np.deg2rad(c.measurement.velocity_noise_deg_s),
        )
        return {f"{config}/t": result.t, **{f"{config}/{name}": result.signals[name] for name in SIGNALS}}
    result = experiment.run()
    pipeline, ekf = experiment.pipeline, experiment.pipeline.estimator
    N = 2 * ekf.n + ekf.p
    context, layout = pipeline.new_context(), ekf.state_layout
    for k in range(result.steps):
        pipeline.step(context, result.t[k], result.q_meas[k], None)
    state = layout.split(context.part("estimator"))
    P = state["covariance"].reshape(N, N, order="F")
    out = {f"{config}/{name}": result.signals[name] for name in SIGNALS}
    out[f"{config}/t"] = result.t
    out[f"{config}/mean_end"] = state["mean"]
    out[f"{config}/P_diag_end"] = np.diag(P).copy()
    out[f"{config}/P_asymmetry_end"] = np.array([np.abs(P - P.T).max()])
    out[f"{config}/P_min_eig_end"] = np.array([np.linalg.eigvalsh(0.5 * (P + P.T)).min()])
    print(f"{config}: {result.status}, {result.steps} steps, {result.wall_time_s:.2f} s", flush=True)
    return out


def relative(new: np.ndarray, old: np.ndarray) -> float:
    """max over columns of max_t |new - old| / max_t |old| (absolute where the column is zero)."""
    new, old = np.atleast_2d(new.T).T, np.atleast_2d(old.T).T
    scale = np.abs(old).max(axis=0)
    scale[scale == 0] = 1.0
    return float((np.abs(new - old).max(axis=0) / scale).max())


def compare(old_file: str, new_file: str, until: dict[str, float]) -> None:
    old, new = np.load(old_file), np.load(new_file)
    configs = sorted({key.split("/")[0] for key in old.files}, key=lambda c: CONFIGS.index(c) if c in CONFIGS else 99)
    print(f"{'config':<24} {'span':>8} " + " ".join(f"{s:>10}" for s in (*SIGNALS, "mean_end", "P_diag_end")))
    for config in configs:
        t = old[f"{config}/t"]
        keep = t <= until.get(config, np.inf)
        cells = [relative(new[f"{config}/{s}"][keep], old[f"{config}/{s}"][keep]) for s in SIGNALS]
        full = config not in until and f"{config}/mean_end" in old.files
        cells += [
            relative(new[f"{config}/{s}"], old[f"{config}/{s}"]) if full else float("nan")
            for s in ("mean_end", "P_diag_end")
        ]
        span = f"{t[keep][-1]:.2f} s"
        print(f"{config:<24} {span:>8} " + " ".join(f"{c:>10.1e}" for c in cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out")
    rec.add_argument("configs", nargs="*", default=CONFIGS)
    rec.add_argument("--perturb-q0", type=float, default=0.0, help="move q0 by this many rad (signals only)")
    cmp = sub.add_parser("compare")
    cmp.add_argument("old")
    cmp.add_argument("new")
    cmp.add_argument("--until-s", nargs="*", default=[], help="NAME=S: compare NAME only up to S seconds")
    args = parser.parse_args()
    if args.command == "record":
        out: dict[str, np.ndarray] = {}
        for config in args.configs:
            out.update(record(config, args.perturb_q0))
        np.savez(args.out, **out)
    else:
        until = {item.split("=")[0]: float(item.split("=")[1]) for item in args.until_s}
        compare(args.old, args.new, until)


if __name__ == "__main__":
    main()
