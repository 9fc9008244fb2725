"""Regenerate ``docs/reproduction.md`` and its figures from the shipped configs.

``tarek reproduce [--out docs]`` runs every chapter VII and IX config, the sample-rate study
and the bound computations, and writes the report beside the dissertation's numbers
(:mod:`tarek.apps.dissertation`), one function per section. Every number in the report is computed
from the runs and the configs or read from :mod:`tarek.apps.dissertation` (the published values); the
prose around them is fixed. It rewrites only its own figure folders (``figures/<config>/``), as a whole with the report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tarek.apps import dissertation as pub
from tarek.config.build import load_experiment
from tarek.outputs.metrics import summarize
from tarek.outputs.plots import write_plots
from tarek.outputs.run_folder import StagedOutput

__all__ = ["reproduce"]

PID_CONFIGS = [f"ch7_pid_test{i}" for i in range(1, 6)]
MAIN_CONFIGS = ["ch7_pid_test1", "ch7_smc", "ch7_smfc", "ch7_smc_payload", "ch7_smfc_payload"]
CH9_CONFIGS = ["ch9_tarek", "ch9_tarek_noise", "ch9_tarek_exciting"]
RATES_HZ = [1000, 2000, 5000, 10000, 20000]


def _signed_max(x: np.ndarray) -> list[float]:
    """Per column, the value of largest magnitude with its sign (as the dissertation reports)."""
    idx = np.abs(x).argmax(axis=0)
    return [float(x[i, j]) for j, i in enumerate(idx)]


def _run(config: str, overrides=(), plots_to: Path | None = None):
    experiment = load_experiment(config, list(overrides))
    result = experiment.run()
    summary = summarize(result, experiment).to_dict()  # the report quotes summary.json's entries
    if plots_to is not None:
        folder = plots_to / config
        folder.mkdir(parents=True, exist_ok=True)
        write_plots(
            result,
            folder,
            config,
            summary.get("theta_true"),
            summary.get("theta_names"),
            theta_units=summary.get("theta_units"),
        )
    return experiment, result, summary


def _fmt(values, spec=".3g") -> str:
    return ", ".join(f"{v:{spec}}" for v in values)


def _list(values) -> str:
    """``[0.24, 0.06, 0.09, 0]``: numbers as a config writes them."""
    return "[" + ", ".join(f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in values) + "]"


def reproduce(out: Path = Path("docs"), progress: bool = True) -> Path:
    """Run everything and write ``out/reproduction.md`` and ``out/figures/<config>/*.png``: staged
    beside them and swapped in together at the end (:class:`~tarek.outputs.run_folder.StagedOutput`), so
    that a kill leaves the earlier report with its figures or the new one with its own."""
    entries = [f"figures/{config}" for config in MAIN_CONFIGS + CH9_CONFIGS] + ["reproduction.md"]
    # only the folders written here are replaced: other figures in out/figures stay
    with StagedOutput(out, "reproduction", entries, shown=out / "reproduction.md") as output:
        figures = output.root / "figures"
        figures.mkdir()
        log = (lambda msg: print(msg, flush=True)) if progress else (lambda msg: None)
        runs = {}
        for config in dict.fromkeys(PID_CONFIGS + MAIN_CONFIGS + CH9_CONFIGS):
            log(f"running {config}")
            runs[config] = _run(config, plots_to=figures if config in MAIN_CONFIGS + CH9_CONFIGS else None)
        rate_study = {}
        for config in ("ch7_smc", "ch7_smfc"):
            for rate in RATES_HZ:
                log(f"running {config} at {rate} Hz")
                step = min(1e-4, 1.0 / rate)
                rate_study[config, rate] = _run(config, [f"control_rate_hz={rate}", f"plant_step_s={step}"])
        log("running ch7_pid_test1 with the exact model in the controller")
        exact_pid = _run("ch7_pid_test1", ["controller_model.link_masses_kg={}"])
        (output.root / "reproduction.md").write_text(_report(runs, rate_study, exact_pid))
        output.commit()
    path = out / "reproduction.md"
    log(f"wrote {path} and {out / 'figures'}/")
    return path


def _errors(run):
    _, result, summary = run
    deg = np.rad2deg
    return (
        _signed_max(deg(result.q - result.q_ref)),
        _signed_max(deg(result.v - result.v_ref)),
        summary["max_abs_torque_nm"],
    )


def _report(runs, rate_study, exact_pid) -> str:
    """The report, one function per section; every number is computed from the runs and configs
    or read from :mod:`tarek.apps.dissertation`."""
    lines: list[str] = []
    add = lines.append
    _header(add, runs)
    _section_7_2_2(add, runs, exact_pid)
    _table_7_3(add, runs)
    _rate_study(add, rate_study)
    _section_7_2_3(add, runs)
    _chapter_ix(add, runs)
    _figures(add)
    return "\n".join(lines) + "\n"


def _masses(robot) -> list[float]:
    return [float(robot.model.inertias[j].mass) for j in range(1, robot.model.njoints)]


def _region(experiment) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The reference's q range, largest |q_dot| and |q_ddot| over the run (deg, deg/s, deg/s^2)."""
    t = np.linspace(0.0, experiment.config.duration, 20001)
    q, v, a = (np.rad2deg(x) for x in experiment.pipeline.trajectory(t))
    return q.min(axis=0), q.max(axis=0), np.abs(v).max(axis=0), np.abs(a).max(axis=0)


def _header(add, runs) -> None:
    exp = runs["ch7_smc"][0]
    plant, model = _masses(exp.plant_model), _masses(exp.controller_model)
    add("# Reproduction of chapters VII and IX")
    add("")
    add("Generated by `tarek reproduce` from the configs in `configs/`; do not edit by hand.")
    add(
        f"Plant: `{exp.config.robot}` (Table 7.1 exact model, m1 = {plant[0]:g} kg, m2 = {plant[1]:g} kg); every "
        f"controller uses the estimated model (m1 = {model[0]:g} kg, m2 = {model[1]:g} kg). Difficult trajectory "
        f"(eqs. 7.1-7.3) on both joints, {exp.config.duration:g} s, plant integrated by RK4 at "
        f'{1e-3 / exp.config.plant_step_s:g} kHz. Errors are actual minus desired; "max" is the value of largest '
        "magnitude, with its sign, as the dissertation reports it."
    )
    add("")


def _section_7_2_2(add, runs, exact_pid) -> None:
    add("## Section 7.2.2: maximum errors on the difficult trajectory")
    add("")
    add("| controller | control rate | max e1, e2 (deg) | max ė1, ė2 (deg/s) | max \\|τ1\\|, \\|τ2\\| (N m) |")
    add("|---|---|---|---|---|")
    for name, key in (("PID (published)", "pid"), ("SMC (published)", "smc"), ("SMFC (published)", "smfc")):
        p = pub.SECTION_7_2_2[key]
        add(f"| {name} | not stated | {_fmt(p['position_deg'])} | {_fmt(p['velocity_deg_s'])} | not stated |")
    for config in PID_CONFIGS:
        e, de, tau = _errors(runs[config])
        exp = runs[config][0]
        gains = exp.pipeline.controller.describe()
        add(
            f"| PID test {config[-1]} (kp, kd, ki = {gains['kp'][0]:g}, {gains['kd'][0]:g}, {gains['ki'][0]:g}) | "
            f"{exp.config.control_rate_hz:g} Hz | {_fmt(e)} | {_fmt(de)} | {_fmt(tau, '.4g')} |"
        )
    for config, label in (("ch7_smc", "SMC"), ("ch7_smfc", "SMFC")):
        e, de, tau = _errors(runs[config])
        add(
            f"| {label} (tarek) | {runs[config][0].config.control_rate_hz:g} Hz | {_fmt(e)} | {_fmt(de)} | "
            f"{_fmt(tau, '.4g')} |"
        )
    add("")
    e_pid, _, _ = _errors(runs["ch7_pid_test1"])
    e_smc, _, tau_smc = _errors(runs["ch7_smc"])
    e_smfc, _, tau_smfc = _errors(runs["ch7_smfc"])
    smc = runs["ch7_smc"][0].pipeline.controller
    bound = np.rad2deg(smc.n_layer / smc.lam)
    add("What differs and why:")
    add("")
    e_pid5 = np.abs(_errors(runs["ch7_pid_test5"])[0])
    published_pid = pub.SECTION_7_2_2["pid"]["position_deg"]
    ratios = np.concatenate([np.abs(e_pid) / np.abs(published_pid), e_pid5 / np.abs(published_pid)])
    pid = runs["ch7_pid_test1"][0]
    excess = _masses(pid.controller_model)[1] - _masses(pid.plant_model)[1]
    l2 = float(np.linalg.norm(pid.plant_model.model.inertias[2].lever))
    gravity = float(np.linalg.norm(pid.plant_model.model.gravity.linear))
    torque = excess * gravity * l2
    inertia = _masses(pid.plant_model)[1] * l2**2
    kps = [runs[c][0].pipeline.controller.kp[0] for c in PID_CONFIGS]
    exact_error = float(np.max(exact_pid[2]["max_abs_position_error_deg"]))
    add(
        f"* **PID.** tarek's PID errors ({_fmt(np.abs(e_pid))} deg for test 1, falling with the gains to "
        f"{_fmt(e_pid5)} deg for test 5) are {ratios.min():.0f} to {ratios.max():.0f} times the "
        f"published {_fmt(published_pid)} deg, which the text attributes to no gain set. They follow from Table 7.1: "
        f"the estimated m2 is {excess:g} kg too heavy, an uncompensated gravity torque of up to {excess:g} x "
        f"{gravity:.3g} x {l2:g} = {torque:.2g} N m on a joint whose inertia m2 l2^2 is {inertia:.3g} kg m^2, i.e. a "
        f"disturbance of order {torque / inertia:.2g} rad/s^2 that a PID with kp = {min(kps):g}..{max(kps):g} "
        f"1/s^2 rejects to degrees. With the exact model in the controller the loop error falls to the zero-order "
        f"hold's {exact_error:.2g} deg at {exact_pid[0].config.control_rate_hz / 1000:g} kHz, so the published "
        "numbers would need a much smaller mismatch than Table 7.1's."
    )
    t73 = pub.TABLE_7_3
    add(
        f"* **SMC and SMFC.** The print gives the same numbers twice for both controllers (a copy error). tarek's SMC "
        f"({_fmt(np.abs(e_smc))} deg) and SMFC ({_fmt(np.abs(e_smfc))} deg) stay inside the boundary-layer bound "
        f"n/λ = {_fmt(bound)} deg, as theory requires; the published "
        f"{_fmt(np.abs(pub.SECTION_7_2_2['smc']['position_deg']))} deg exceed that bound, so they cannot come from "
        f"Table 7.3's λ = {t73['lambda'][0]:g} and n = {_fmt(t73['n'], 'g')} with the surfaces inside their layers."
    )
    add(
        f"* **Torques.** Peak torques are set by the trajectory and gravity: SMC {_fmt(tau_smc, '.4g')} N m, SMFC "
        f"{_fmt(tau_smfc, '.4g')} N m (the SMFC's peak differs from the SMC's by "
        f"{100 * (max(np.array(tau_smfc) / np.array(tau_smc)) - 1):+.2g} %). "
        "The published torque figures are not given as numbers."
    )
    rates = {c: runs[c][0].config.control_rate_hz / 1000 for c in ("ch7_smc", "ch7_smfc", "ch7_pid_test1")}
    sliding = (
        f"{rates['ch7_smc']:g} kHz"
        if rates["ch7_smc"] == rates["ch7_smfc"]
        else (f"{rates['ch7_smc']:g} and {rates['ch7_smfc']:g} kHz")
    )
    add(
        f'* **Sample rate.** The dissertation gives no sample rate, only a "control bandwidth" of '
        f"{pub.CONTROL_BANDWIDTH_HZ:g} Hz. With Table 7.3's gains the sliding surfaces are fast first-order filters "
        f"(see the rate study below); tarek runs SMC and SMFC at {sliding}, where they are stable, and the PID at "
        f"{rates['ch7_pid_test1']:g} kHz."
    )
    add("")


def _table_7_3(add, runs) -> None:
    add("## Table 7.3 and the computed gains")
    add("")
    exp = runs["ch7_smc"][0]
    smc_d = exp.pipeline.controller.describe()
    b = smc_d["bounds"]
    errors = exp.config.controller.bounds.mass_error_kg
    margin = 1 + exp.config.controller.bounds.velocity_margin
    q_lo, q_hi, v_max, a_max = _region(exp)
    add(
        "SMC (eqs. 4.49-4.52), computed by tarek from the estimated model, Table 7.1's maximum errors "
        f"({', '.join(f'{v:g} kg' for v in errors.values())}) and the region the trajectory visits (q in "
        f"[{q_lo.min():.3g}, {q_hi.max():.3g}] deg, |q̇| up to {margin:g} x {v_max.max():.3g} deg/s, "
        f"|q̈d| up to {margin:g} x {a_max.max():.3g} deg/s^2):"
    )
    add("")
    add("| quantity | joint 1 | joint 2 | published |")
    add("|---|---|---|---|")
    add(f"| λ (1/s) | {smc_d['lambda'][0]:g} | {smc_d['lambda'][1]:g} | {_fmt(pub.TABLE_7_3['lambda'], 'g')} |")
    add(f"| n (rad/s) | {smc_d['n'][0]:g} | {smc_d['n'][1]:g} | {_fmt(pub.TABLE_7_3['n'], 'g')} |")
    add(
        f"| k (N m s/rad) | {smc_d['P'][0] - 0.5 * sum(b['mdot_max'][0]):.4g} | "
        f"{smc_d['P'][1] - 0.5 * sum(b['mdot_max'][1]):.4g} | {_fmt(pub.TABLE_7_3['k'], 'g')} |"
    )
    add(
        f"| max \\|Ṁ\\| row sum / 2 | {0.5 * sum(b['mdot_max'][0]):.4g} | {0.5 * sum(b['mdot_max'][1]):.4g} | "
        f"not printed |"
    )
    add(f"| P (N m s/rad) | {smc_d['P'][0]:.4g} | {smc_d['P'][1]:.4g} | not printed |")
    add(f"| ΔN max (N m) | {b['delta_n_max'][0]:.4g} | {b['delta_n_max'][1]:.4g} | not printed |")
    add(f"| W max (N m) | {b['w_max'][0]:.4g} | {b['w_max'][1]:.4g} | not printed |")
    add(f"| Q (N m) | {smc_d['Q'][0]:.4g} | {smc_d['Q'][1]:.4g} | not printed |")
    add("")
    smfc_exp = runs["ch7_smfc"][0]
    smfc = smfc_exp.pipeline.controller.describe()
    g = smfc["bounds"]
    p = pub.SECTION_7_1_3
    add(f"SMFC (sections 6.4 and 7.1.3), same inputs, η = {smfc_exp.config.controller.eta[0]:g}:")
    add("")
    add("| quantity | tarek joint 1 | tarek joint 2 | printed |")
    add("|---|---|---|---|")
    rows = [
        ("β_min (min of (M⁻¹M̂)_ii)", "beta_min"),
        ("β_max", "beta_max"),
        ("β = √(β_max/β_min)", "beta"),
        ("G = 1/√(β_min β_max)", "G"),
        ("F = max \\|M⁻¹ΔN\\| (rad/s²)", "F"),
        ("U = max \\|q̈d − λė\\| (rad/s²)", "U"),
        ("K_Fz\\|max (rad/s²)", "K"),
    ]
    for label, key in rows:
        printed = p["K_Fz_max"] if key == "K" else p[key]
        add(f"| {label} | {g[key][0]:.4g} | {g[key][1]:.4g} | {_fmt(printed, 'g')} |")
    add(
        f"| max \\|(M⁻¹M̂)_12\\|, \\|(M⁻¹M̂)_21\\| | {g['M_off'][0][1]:.2g} | {g['M_off'][1][0]:.4g} | "
        f"{p['M_off']['M12']:g}, {p['M_off']['M21']:g} |"
    )
    add("")
    add(
        "Where the printed derivation is inconsistent, and what tarek uses instead (derivation in "
        "`tarek/control/bounds.py`, `smfc_gains`):"
    )
    add("")
    beta, F, U, G, eta = p["beta"][0], p["F"][0], p["U"][0], p["G"][0], p["eta"][0]
    inverse, Q = 1 / beta, p["Q"][0]

    def printed_formula(M):
        return beta * (F + (1 - inverse) * U + G * M * Q + eta)

    add(
        f"* The printed formula does not give the printed results: {beta:g} ({F:g} + (1 − {inverse:.3g}) {U:g} + "
        f"{G:g} · {p['M_off']['M12']:g} · {Q:g} + {eta:g}) = {printed_formula(p['M_off']['M12']):.1f}, not "
        f"{p['K_Fz_max'][0]:g}, and with M21 = {p['M_off']['M21']:g}: {printed_formula(p['M_off']['M21']):.1f}, "
        f"not {p['K_Fz_max'][1]:g}."
    )
    add("* The worst case of \\|A_ii G_i − 1\\| for A_ii G_i in [1/β, β] is β − 1, not 1 − 1/β.")
    add(
        "* The coupling term must carry the other joint's whole fuzzy torque G_j (U_j + K_j), not a bound Q_j of the "
        "desired acceleration (the print also sets that acceleration to zero, while the difficult trajectory reaches "
        f"{a_max.max():.3g} deg/s²). tarek solves the coupled inequalities K = (I − B)⁻¹ c; here the coupling "
        f"(spectral radius {g['coupling_spectral_radius']:.2g}) is negligible because (M⁻¹M̂)_12 vanishes for "
        f"point masses."
    )
    add(
        f'* U: the print takes q̈d = 0 and "\\|ė\\|max = {p["beta_max"][0]:g}" (the β_max value) and obtains {U:g}; '
        "tarek bounds \\|ė\\| ≤ 2n inside the layer (\\|s\\| ≤ n and \\|e\\| ≤ n/λ), so U = \\|q̈d\\|max + 2λn."
    )
    m_hat = _masses(smfc_exp.controller_model)[0]
    error_1 = list(smfc_exp.config.controller.bounds.mass_error_kg.values())[0]
    add(
        f"* β: the printed range {p['beta_min'][0]:g}-{p['beta_max'][0]:g} puts M⁻¹M̂ below one for every mass in "
        f"the box; with the estimate {m_hat:g} kg between {m_hat:g} − {error_1:g} and {m_hat:g} + {error_1:g} kg "
        f"the ratio must straddle one, as tarek's {g['beta_min'][0]:.3g}-{g['beta_max'][0]:.3g} does. F = {F:g} "
        f"matches no unit we can reconstruct (tarek: {_fmt(g['F'], '.3g')} rad/s², dominated by the gravity error on "
        "the light joint 2)."
    )
    add(
        f"* The velocity range ±{p['velocity_range_deg_s']:g} deg/s of the printed table does match the difficult "
        f"trajectory's largest speed ({v_max.max():.3g} deg/s)."
    )
    add("")


def _rate_study(add, rate_study) -> None:
    add(f"## Sample rate: why {RATES_HZ[0] / 1000:g} kHz is far from enough")
    add("")
    add(
        "Inside the boundary layer the surface obeys a first-order filter: for the SMC M ṡ ≈ −(Q/n + P) s + ..., rate "
        "a_i = (Q_i/n_i + P_i) max (M̂⁻¹)_ii; for the SMFC ṡ_i ≈ −(A_ii G_i K_i / n_i) s_i + ..., rate at most "
        "β_max G K / n. Sampled with a zero-order hold of period T the update is s_{k+1} ≈ (1 − aT) s_k: stable for "
        "aT < 2, without overshoot for aT < 1."
    )
    add("")
    rates = {
        config: rate_study[config, RATES_HZ[-1]][0].pipeline.controller.describe()["required_rate_hz"]
        for config in ("ch7_smc", "ch7_smfc")
    }
    add(f"Computed rates a (1/s): SMC {_fmt(rates['ch7_smc'], '.4g')}, SMFC {_fmt(rates['ch7_smfc'], '.4g')}.")
    add("")
    add("| controller | control rate (Hz) | max a T | max \\|e1\\|, \\|e2\\| (deg) | max \\|s\\|/n | status |")
    add("|---|---|---|---|---|---|")
    for (config, rate), (exp, result, summary) in rate_study.items():
        a = np.array(exp.pipeline.controller.describe()["required_rate_hz"])
        s_ratio = np.abs(result.signals["s"]).max(axis=0) / exp.pipeline.controller.n_layer
        add(
            f"| {config.split('_')[1].upper()} | {rate} | {a.max() / rate:.2f} | "
            f"{_fmt(summary['max_abs_position_error_deg'])} | "
            f"{_fmt(s_ratio, '.3g')} | {summary['status']} |"
        )
    add("")
    for config in ("ch7_smc", "ch7_smfc"):
        exp_ref, _, s_ref = rate_study[config, RATES_HZ[-1]]
        ctrl = exp_ref.pipeline.controller
        layer_bound = np.rad2deg(ctrl.n_layer / ctrl.lam)
        failing = [
            r
            for r in RATES_HZ
            if np.any(np.array(rate_study[config, r][2]["max_abs_position_error_deg"]) > layer_bound)
        ]
        converged = [
            r
            for r in RATES_HZ
            if np.allclose(
                rate_study[config, r][2]["max_abs_position_error_deg"], s_ref["max_abs_position_error_deg"], rtol=0.05
            )
        ]
        add(
            f"* {config.split('_')[1].upper()}: the bound |e| <= n/λ fails at "
            f"{', '.join(f'{r} Hz' for r in failing) or 'no tested rate'}; "
            f"the maximum errors are within 5 % of the {RATES_HZ[-1] / 1000:g} kHz run from {min(converged)} Hz on."
        )
    add("")
    add(f"The dissertation's {pub.CONTROL_BANDWIDTH_HZ:g} Hz cannot be the sample rate of these gains.")
    add("")


def _section_7_2_3(add, runs) -> None:
    add("## Section 7.2.3: payload test")
    add("")
    exp = runs["ch7_smc_payload"][0]
    event = exp.config.events[0]
    allowance = exp.config.controller.bounds.payload_kg
    link2 = _masses(exp.plant_model)[1]
    add(
        f"Plant link `{event.link}` carries +{event.mass_kg:g} kg (m2 = {link2 + event.mass_kg:g} kg) "
        f"from {event.start_s:g} s "
        f"to {event.end_s:g} s. The gains are computed with a "
        f"{', '.join(f'{v:g} kg payload allowance on `{k}`' for k, v in allowance.items())} "
        "(`controller.bounds.payload_kg`), which raises them:"
    )
    add("")
    window_label = f"{event.start_s:g}-{event.end_s:g} s"
    add(
        f"| controller | gains | max \\|e\\| without / with payload (deg) | max \\|e\\| in {window_label} (deg) | max "
        "\\|ė\\| (deg/s) | max \\|τ\\| (N m) |"
    )
    add("|---|---|---|---|---|---|")
    for base, loaded, label, key in (
        ("ch7_smc", "ch7_smc_payload", "SMC", "Q"),
        ("ch7_smfc", "ch7_smfc_payload", "SMFC", "K_Fz_max"),
    ):
        _, r0, s0 = runs[base]
        exp1, r1, s1 = runs[loaded]
        window = (r1.t >= event.start_s) & (r1.t < event.end_s)
        e_window = np.rad2deg(np.abs(r1.q - r1.q_ref)[window]).max(axis=0)
        gains = exp1.pipeline.controller.describe()[key]
        add(
            f"| {label} | {key} = {_fmt(gains, '.4g')} | {_fmt(s0['max_abs_position_error_deg'])} / "
            f"{_fmt(s1['max_abs_position_error_deg'])} | {_fmt(e_window)} | "
            f"{_fmt(s1['max_abs_velocity_error_deg_s'])} | "
            f"{_fmt(s1['max_abs_torque_nm'], '.4g')} |"
        )
    add("")
    rate = exp.config.control_rate_hz
    add(
        "The dissertation observes no deterioration of positional accuracy and slightly more chattering while the "
        "payload is carried. In tarek the errors stay inside n/λ throughout (tests/test_sliding.py); they "
        "change by the "
        "factors in the table (the heavier gains hold a different balance of s against the gravity error). The "
        "velocity errors show short spikes when the payload is picked up and put down (steps in the plant's mass; "
        f"see the figures) and no chattering at {rate / 1000:g} kHz. The remark that the payload "
        '"eliminates the steady-state errors" has no counterpart: the simulated plant has no Coulomb friction.'
    )
    add("")


def _figures(add) -> None:
    add("## Figures")
    add("")
    add("The dissertation's figures and tarek's regenerated counterparts (one panel per joint):")
    add("")
    add("| figure | title | tarek |")
    add("|---|---|---|")
    for number, (title, config, png) in pub.FIGURES.items():
        add(f"| {number} | {title} | [`{config}/{png}`](figures/{config}/{png}) |")
    add("")


def _identifiability(trajectory, duration: float):
    """Singular values and right singular vectors of the p1..p4 regressor stacked along a trajectory."""
    from tarek.dynamics.closed_form import PlanarArm

    q, v, a = trajectory(np.linspace(0.0, duration, 2001))
    Y = np.vstack([PlanarArm.regressor(*state) for state in zip(q, v, a, strict=True)])
    _, S, Vt = np.linalg.svd(Y, full_matrices=False)
    return S, Vt


def _chapter_ix(add, runs) -> None:
    add("## Chapter IX: TAREK")
    add("")
    exp = runs["ch9_tarek"][0]
    c = exp.config
    truth = runs["ch9_tarek"][2]["theta_true"]
    gains = exp.pipeline.controller.describe()
    add(
        "Section 9.4 shows two figures, the filtering position and velocity errors (Figures 9.3, 9.4), and "
        'concludes that "TAREK could work almost like SMFC"; it prints no numbers and no parameter estimates. '
        f"tarek runs the same setting (`ch9_tarek`: planar arm with true p = {_list(truth)} kg m², filter from "
        f"{_list(c.estimator.initial_estimate)}, R = {c.estimator.R[0]:g} I, Q1 = {c.estimator.Q1[0]:g} I, "
        f"Q2 = {c.estimator.Q2[0]:g} I, P(0) = {c.estimator.P0_q[0]:g} I, difficult trajectory, the SMFC of chapter "
        f"VII with its published gains {' / '.join(f'{k:g}' for k in gains['K_Fz_max'])}, "
        f"{c.control_rate_hz / 1000:g} kHz), the same with position noise (`ch9_tarek_noise`), and on an exciting "
        "trajectory (`ch9_tarek_exciting`)."
    )
    add("")
    add(
        "| config | max \\|e\\| (deg) | filter \\|q̂ − q\\| after 1 s (deg) | filter \\|q̇̂ − q̇\\| after 1 s (deg/s) | "
        "θ̂ final (p1..p4) | NIS mean |"
    )
    add("|---|---|---|---|---|---|")
    for config in CH9_CONFIGS:
        _, _, s = runs[config]
        add(
            f"| {config} | {_fmt(s['max_abs_position_error_deg'])} | "
            f"{_fmt(s['max_abs_filter_position_error_after_1s_deg'])} | "
            f"{_fmt(s['max_abs_filter_velocity_error_after_1s_deg_s'])} | {_fmt(s['theta_hat_final'], '.4f')} | "
            f"{s['filter_nis_mean']:.3g} |"
        )
    add("")
    e9 = max(runs["ch9_tarek"][2]["max_abs_position_error_deg"])
    f9 = max(runs["ch9_tarek"][2]["max_abs_filter_position_error_after_1s_deg"])
    controller = exp.pipeline.controller
    noise = np.deg2rad(runs["ch9_tarek_noise"][0].config.measurement.position_noise_deg[0])
    add(
        f"TAREK tracks like an SMFC, with errors of about {e9:.2g} deg: above the boundary-layer bound "
        f"n/λ = {' / '.join(f'{x:.2g}' for x in np.rad2deg(controller.n_layer / controller.lam))} deg, which holds "
        "for the surface of the *estimated* state; the filter's own position "
        f"error (up to {f9:.2g} deg after the first second) adds to it. The parameters do **not** converge on the "
        "difficult trajectory, and the dissertation does not claim they do. The NIS is far below its expected value "
        f"({exp.plant_model.n} for {exp.plant_model.n} joints) because R = {c.estimator.R[0]:g} rad² is much larger "
        f"than the actual measurement noise (none, or ({noise:.2g} rad)²); tuned to the true variance the filter "
        "passes the noise into the SMFC and the loop diverges (see `configs/ch9_tarek_noise.yaml` and "
        "docs/robustness.md)."
    )
    add("")
    exp = runs["ch9_tarek"][0]
    S, Vt = _identifiability(exp.pipeline.trajectory, exp.config.duration)
    exp_x = runs["ch9_tarek_exciting"][0]
    Sx, _ = _identifiability(exp_x.pipeline.trajectory, exp_x.config.duration)
    _, _, s9 = runs["ch9_tarek"]
    error = np.array(s9["theta_hat_final"]) - np.array(s9["theta_true"])
    along = float(abs(Vt[-1] @ error) / np.linalg.norm(error))
    add("### Identifiability along the difficult trajectory")
    add("")
    add(
        "The dynamics are linear in p: τ = Y_p(q, q̇, q̈) p (`PlanarArm.regressor`). Stacked along a trajectory, "
        "the singular values of Y_p say how well each combination of p1..p4 is excited:"
    )
    add("")
    add("| trajectory | singular values | condition number |")
    add("|---|---|---|")
    q_lo, q_hi, _, _ = _region(exp)
    add(
        f"| difficult (both joints alike, q in [{q_lo.min():.3g}, {q_hi.max():.3g}] deg) | {_fmt(S, '.3g')} | "
        f"{S[0] / S[-1]:.0f} |"
    )
    add(f"| exciting (`ch9_tarek_exciting`) | {_fmt(Sx, '.3g')} | {Sx[0] / Sx[-1]:.1f} |")
    add("")
    add("On the difficult trajectory the well-excited combinations are (right singular vectors, strongest first):")
    add("")
    for k, vec in enumerate(Vt):
        terms = " ".join(f"{c:+.2f} p{i + 1}" for i, c in enumerate(vec))
        add(f"* σ{k + 1} = {S[k]:.3g}: {terms}")
    add("")
    xq_lo, xq_hi, _, _ = _region(exp_x)
    cos_range = np.cos(np.deg2rad([q_lo[1], q_hi[1]]))
    final_x = np.array(runs["ch9_tarek_exciting"][2]["theta_hat_final"])
    add(
        f"The last one is barely excited. The error of ch9_tarek's final estimate, {_fmt(error, '+.3f')}, lies "
        f"{100 * along:.0f} % along it: the filter learns the combinations the trajectory excites and leaves the "
        f"weak one wherever the initial estimate put it. Because q2 only sweeps {q_lo[1]:.3g} to {q_hi[1]:.3g} deg, "
        f"cos q2 stays between {cos_range.min():.2f} and {cos_range.max():.2f}, and p1 and p3 act mostly through the "
        "sum p1 + 2 p3 cos q2 of M11: the weak direction trades one for the other at nearly constant sum. On the "
        f"exciting trajectory (q2 sweeping {xq_lo[1]:.3g} to {xq_hi[1]:.3g} deg and q1 {xq_lo[0]:.3g} to "
        f"{xq_hi[0]:.3g} deg at different frequencies, condition number {Sx[0] / Sx[-1]:.1f}) all four converge: "
        f"final estimate {_fmt(final_x, '.4f')} against {_list(truth)}, within "
        f"{np.abs(final_x - np.array(truth)).max():.1e}."
    )
    add("")
    add(
        "Figures 9.3 and 9.4 correspond to "
        "[`ch9_tarek/filter_position_errors.png`](figures/ch9_tarek/filter_position_errors.png) "
        "and [`ch9_tarek/filter_velocity_errors.png`](figures/ch9_tarek/filter_velocity_errors.png); the parameter "
        "estimates are in [`ch9_tarek/parameters.png`](figures/ch9_tarek/parameters.png) and "
        "[`ch9_tarek_exciting/parameters.png`](figures/ch9_tarek_exciting/parameters.png)."
    )
    add("")
