"""The ``tarek`` command line."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path

from tarek.blocks.status import RunStatus
from tarek.errors import ConfigError, TarekError
from tarek.outputs.run_folder import ROBOT_FOLDER, OutputFile, RunFolder, is_run_output, writable_folder

__all__ = ["main"]


def _info(args: argparse.Namespace) -> None:
    from tarek.dynamics.base_parameters import base_parameters
    from tarek.dynamics.model import RobotModel

    robot = RobotModel.load(args.robot, locked_joints=args.lock)
    print(robot.describe())
    base = base_parameters(robot)
    values = base.from_standard(robot.standard_parameters())
    print(f"base inertial parameters ({base.count} of {10 * robot.n} standard):")
    width = max(len(name) for name in base.names)
    for name, value, expression in zip(base.names, values, base.expressions, strict=True):
        print(f"  {name:<{width}} = {value: .6g}    ({expression})")


DEFAULT_EXPERIMENT = "ch9_tarek"


def output_folder(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a folder to write into, created now: an error before any work if it, or a
    parent, is a file, or if nothing can be written there (read-only, /proc, permissions)."""
    return writable_folder(path, option)


#: top-level keys of the configs that are not experiments, and the command that runs each
_OTHER_KINDS = {
    ("excitation", "estimation", "simulation", "physically_consistent", "joints"): "identify",
    ("experiment", "grid", "random"): "sweep",
}


def _kind_hint(config: str | Path) -> str:
    """For a config of another kind given to ``run``: which command runs it (else empty)."""
    from tarek.config import read_config_data

    try:
        data, file = read_config_data(config, "*.yaml")
    except TarekError:
        return ""
    for keys, command in _OTHER_KINDS.items():
        if any(key in data for key in keys):
            return f"; {file.name} is a config for `tarek {command}`: run `tarek {command} {config}`"
    return ""


def _list(args: argparse.Namespace) -> int:
    from tarek.config import CONFIG_DIR, read_yaml, shipped_names

    if args.robots:
        return _list_robots()
    for title, pattern, command in (
        ("experiments", "*.yaml", "run"),
        ("identifications", "identify_*.yaml", "identify"),
        ("sweeps", "sweep_*.yaml", "sweep"),
    ):
        print(f"{title} (tarek {command} NAME):")
        for name in shipped_names(pattern):
            data = read_yaml(CONFIG_DIR / f"{name}.yaml") or {}
            print(f"  {name:<24} {data.get('description', '') if isinstance(data, dict) else ''}")
    return 0


def _check_reference(experiment) -> None:
    """``--check``'s warnings: the reference beyond the arm's limits (tarek.outputs.feasibility)."""
    from tarek.outputs.feasibility import NO_ACCELERATION_LIMITS, reference_excesses

    excesses = reference_excesses(
        experiment.pipeline.trajectory, experiment.plant_model, experiment.duration, experiment.plant.torque_limit
    )
    for excess in excesses:
        print(f"warning: {excess}")
    print(f"reference within the arm's limits: {'no' if excesses else 'yes'} ({NO_ACCELERATION_LIMITS})")


def _list_robots() -> int:
    """example-robot-data's robots by kind, arms first, each with its moving joints as tarek loads it."""
    from tarek.dynamics.robot_kinds import robots_by_kind
    from tarek.dynamics.urdf import example_robot_names, example_robot_urdf, read_urdf
    from tarek.errors import ModelError

    print("example-robot-data robots by kind (tarek info NAME; in a config: robot: NAME):")
    for kind, names in robots_by_kind(example_robot_names()).items():
        if not names:
            continue
        print(f"{kind}:")
        for name in names:
            try:
                n = read_urdf(example_robot_urdf(name))[0].nv
                shown = f"{n} joint{'s' * (n != 1)}" if n else "no moving joint"
            except ModelError as exc:
                shown = str(exc).split(";")[0].removeprefix(f"example-robot-data robot {name!r} ")
            print(f"  {name:<28} {shown}")
    return 0


def _run(args: argparse.Namespace) -> int:
    """``tarek run``; an error found when the experiment is built that a ``--set`` caused names it."""
    from tarek.config import find_config
    from tarek.config.loading import named_by_override

    try:
        return _run_config(args)
    except ConfigError as exc:
        try:
            file = find_config(args.config or DEFAULT_EXPERIMENT)
        except ConfigError:
            raise exc from None
        raise named_by_override(exc, file, args.set) from None


def _run_config(args: argparse.Namespace) -> int:
    from tarek.config.build import build
    from tarek.outputs.results import OptionalSteps, write_outputs
    from tarek.outputs.terminal import format_summary

    folder = RunFolder(args.out) if args.out and not args.check else None
    config, file = _load_run_config(args.config or DEFAULT_EXPERIMENT, args.set)
    if args.check:
        experiment = build(config, file)
        steps = int(round(experiment.duration * experiment.control_rate_hz))
        print(f"{file.name}: valid: {experiment.robot}, {experiment.pipeline.controller.kind}, {steps} control steps")
        _check_reference(experiment)
        return 0
    with folder or RunFolder(default_out(config, file, args.set)) as folder:
        experiment = build(config, file)
        print(f"running {file.name} -> {folder.path}", file=sys.stderr)
        result = experiment.run(progress=not args.quiet, interruptible=True)
        interrupted = result.run_status is RunStatus.INTERRUPTED
        if interrupted and not result.steps:
            raise KeyboardInterrupt  # nothing computed to keep
        optional = OptionalSteps()  # the plots and the animation: the run is written without them if they fail
        summary = write_outputs(result, experiment, folder.staging, not args.no_plots, folder.path, optional=optional)
        if args.animate:
            optional.attempt("--animate", lambda: _animation(folder.staging), lambda: _unlink_page(folder.staging))
        out = folder.commit()
    print(format_summary(summary))
    print(_written(out, experiment, args.no_plots or "the plots" in optional.skipped))
    if args.animate and "--animate" not in optional.skipped:
        print(f"wrote {out / 'animation.html'}")
    outcome = _optional_outcome(optional, out)
    if interrupted:
        print(f"tarek: interrupted: kept the {result.steps} steps run in {out}", file=sys.stderr)
        return 130
    if outcome is not None:
        return outcome
    return 0 if result.run_status is RunStatus.OK else 1


def _optional_outcome(optional, out: Path) -> int | None:
    """Print the failures of the steps after the simulation that the run was written without, and
    a Ctrl-C that stopped them; the exit status they give (130 interrupted, 2 failed), else None."""
    for failure in optional.failures:
        print(f"tarek: error: {failure}; the run is written in {out}", file=sys.stderr)
    if optional.interrupted:
        without = " and ".join(optional.skipped)
        print(f"tarek: interrupted in {optional.interrupted}: kept the run without {without} in {out}", file=sys.stderr)
        return 130
    return 2 if optional.failures else None


def _animation(run_dir: Path) -> None:
    from tarek.apps.animation import write_animation

    write_animation(run_dir)


def _unlink_page(run_dir: Path) -> None:
    (run_dir / "animation.html").unlink(missing_ok=True)


def _load_run_config(config: str, overrides: list[str]):
    """An experiment config and its file; a config of another kind names its command."""
    from tarek.config import load_config

    try:
        return load_config(config, overrides)
    except ConfigError as exc:
        raise ConfigError(f"{exc}{_kind_hint(config)}", exc.details) from None


def default_out(config, file: Path, overrides: list[str], suffix: str = "") -> Path:
    """``results/<config name><suffix>``; with ``--set`` overrides that change the config, a short
    hash of the resolved config is appended (``results/ch7_smfc-1a2b3c4d``), so that runs with
    other values do not replace each other's folder (the same values give the same folder)."""
    from tarek.config import load_config

    name = f"{file.stem}{suffix}"
    resolved = json.dumps(config.model_dump(mode="json"), sort_keys=True)
    try:
        as_written = json.dumps(load_config(file)[0].model_dump(mode="json"), sort_keys=True)
    except ConfigError:  # the file is valid only with the overrides
        as_written = None
    if overrides and resolved != as_written:
        name += "-" + hashlib.sha256(resolved.encode()).hexdigest()[:8]
    return Path("results") / name


def _animate(args: argparse.Namespace) -> int:
    from tarek.apps.animation import write_animation

    if not Path(args.run_dir).is_dir():  # before OutputFile, which would create it
        raise ConfigError(f"{args.run_dir}: no such folder (give a folder written by tarek run)")
    with OutputFile(args.output or Path(args.run_dir) / "animation.html", "-o") as output:
        write_animation(args.run_dir, output.staging)
        path = output.commit()
    print(f"wrote {path}")
    return 0


def _written(out: Path, experiment, no_plots: bool) -> str:
    from tarek.outputs.timeseries import TIMESERIES

    robot = ", robot/" if (out / ROBOT_FOLDER).is_dir() else ""
    return f"wrote {out}/summary.json, {TIMESERIES[experiment.config.output.format]}, config.yaml{robot}" + (
        "" if no_plots else " and plots"
    )


def _reproduce(args: argparse.Namespace) -> int:
    from tarek.apps.reproduction import reproduce

    reproduce(output_folder(args.out))
    return 0


def _export_fmu(args: argparse.Namespace) -> int:
    from tarek.fmu import build_fmu

    if args.output:
        target = Path(args.output)
        if target.suffix == ".fmu":
            output_folder(target.parent, "-o")
            if target.is_dir():
                raise ConfigError(
                    f"-o {target}: is a folder; give a folder to write into or a file name ending in .fmu"
                )
        else:
            output_folder(target, "-o")
    path = build_fmu(args.config, args.output, plant=args.plant, overrides=args.set, fmi_version=args.fmi_version)
    print(f"wrote {path}")
    return 0


def _export_controller(args: argparse.Namespace) -> int:
    from tarek.deploy import export_controller

    path = export_controller(
        args.config, output_folder(args.output, "-o"), overrides=args.set, ros2_control=args.ros2_control
    )
    print(f"wrote {path}")
    return 0


def _bench_controller(args: argparse.Namespace) -> int:
    from tarek.deploy import bench_controller

    t = bench_controller(args.folder)
    print(
        f"{t['calls']} do_step calls on {t['cpu']} ({t['machine']}): p50 {t['p50_us']:.2f} us, "
        f"p99 {t['p99_us']:.2f} us, p99.9 {t['p99_9_us']:.2f} us, max {t['max_us']:.2f} us"
    )
    for note in t["notes"]:
        print(note)
    return 0


def _cosim(args: argparse.Namespace) -> int:
    from tarek.config.build import build
    from tarek.fmu import cosimulate
    from tarek.outputs.results import OptionalSteps, write_outputs
    from tarek.outputs.terminal import format_summary

    folder = RunFolder(args.out, owns=_cosim_output) if args.out else None
    config, file = _load_run_config(args.config, args.set)
    with folder or RunFolder(default_out(config, file, args.set, "_cosim"), owns=_cosim_output) as folder:
        experiment = build(config, file)
        # the FMUs that ran stay in the run folder, beside the numbers they gave
        run = cosimulate(experiment, fmu_folder=folder.staging, progress=not args.quiet, fmi_version=args.fmi_version)
        result = run.result
        optional = OptionalSteps()  # the plots: the run is written without them if they fail
        staging, plots = folder.staging, not args.no_plots
        summary = write_outputs(result, experiment, staging, plots, folder.path, run.summary, optional)
        out = folder.commit()
    print(format_summary(summary))
    fmus = ", ".join(sorted(p.name for p in out.glob("*.fmu")))
    print(_written(out, experiment, args.no_plots or "the plots" in optional.skipped) + f"; the FMUs that ran: {fmus}")
    outcome = _optional_outcome(optional, out)
    if outcome is not None:
        return outcome
    return 0 if result.run_status is RunStatus.OK else 1


def _cosim_output(name: str) -> bool:
    """Whether ``name`` is a file ``tarek cosim`` writes into its folder: a run's, and its FMUs."""
    return is_run_output(name) or name.endswith(".fmu")


def _sweep(args: argparse.Namespace) -> int:
    from tarek.sweep import sweep
    from tarek.sweep.report import format_report

    if args.out:
        output_folder(args.out)
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise ConfigError("--workers starts a local cluster; with --scheduler the cluster's workers run the sweep")
    if args.run_timeout is not None and not args.run_timeout > 0:  # not NaN either
        raise ConfigError(f"--run-timeout must be a number of seconds > 0, got {args.run_timeout}")
    summary, out = sweep(
        args.sweep,
        args.out,
        args.scheduler,
        args.workers,
        plots=not args.no_plots,
        progress=not args.quiet,
        run_timeout=args.run_timeout,
    )
    print(format_report(summary, out) + ("" if args.no_plots else " and plots/"))
    return 0 if summary["complete"] else 130


def _tune(args: argparse.Namespace) -> int:
    from tarek.apps.tune import format_tuning, tune, tuned_config

    output = OutputFile(args.output, "-o") if args.output else None
    config, file = _load_run_config(args.config, args.set)
    tuning, experiment = tune(config, file, args.bandwidth_hz, args.damping)
    print(format_tuning(tuning, experiment.controller_model.joint_names, experiment.control_rate_hz))
    if output is not None:
        with output:
            output.staging.write_text(tuned_config(config, file, tuning))
            path = output.commit()
        print(f"wrote {path} (tarek run {path})")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from tarek.apps.identify import run  # imported on use: identification pulls in scipy.optimize

    return run(args)


def build_parser() -> argparse.ArgumentParser:
    from tarek import __version__

    parser = argparse.ArgumentParser(prog="tarek", description=__doc__)
    parser.add_argument("--version", action="version", version=f"tarek {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help=VERBOSE_HELP)
    # --verbose also after the command (tarek run x --verbose); SUPPRESS keeps the one given before it
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help=VERBOSE_HELP)
    commands = parser.add_subparsers(dest="command", required=True)
    add_parser = commands.add_parser
    commands.add_parser = lambda *a, **k: add_parser(*a, parents=[verbose], **k)  # type: ignore[method-assign]
    listing = commands.add_parser("list", help="the shipped configs: experiments, identifications, sweeps")
    listing.add_argument(
        "--robots", action="store_true", help="list example-robot-data's robots instead, by kind (arms first)"
    )
    listing.set_defaults(func=_list)
    info = commands.add_parser("info", help="describe a robot: joints, masses, base inertial parameters")
    info.add_argument("robot", help="URDF path or example-robot-data name (e.g. urdf/two_link_arm.urdf, ur5)")
    info.add_argument("--lock", action="append", default=[], metavar="JOINT", help="lock a joint (repeatable)")
    info.set_defaults(func=_info)
    run = commands.add_parser("run", help="simulate an experiment config and write summary.json, CSV and plots")
    run.add_argument("config", nargs="?", help=f"config file or shipped config name (default: {DEFAULT_EXPERIMENT})")
    run.add_argument("--out", help="output folder (default: results/<config name>)")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key, e.g. --set controller.kp=150 --set duration=1.0 (repeatable)",
    )
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--animate", action="store_true", help="also write animation.html (see tarek animate)")
    run.add_argument(
        "--check",
        action="store_true",
        help="validate the config and build the experiment (robot, gains, events), warn where the reference "
        "needs more speed or torque than the arm's limits allow, then stop: no simulation, nothing written",
    )
    run.set_defaults(func=_run)
    animate = commands.add_parser(
        "animate", help="write a self-contained 3D replay of a run (animation.html) that opens offline in a browser"
    )
    animate.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by tarek run (config.yaml, time series)")
    animate.add_argument("-o", "--output", help="the HTML file (default: RUN_DIR/animation.html)")
    animate.set_defaults(func=_animate)
    fmu = commands.add_parser(
        "export-fmu",
        help="build a native FMI 2.0 or 3.0 co-simulation FMU (no Python inside) of a config's pipeline (or --plant)",
    )
    fmu.add_argument("config", help="config file or shipped config name")
    fmu.add_argument("-o", "--output", help="output folder or .fmu path (default: fmu/)")
    fmu.add_argument(
        "--plant", action="store_true", help="export the plant (exact model, RK4 sub-steps, events) instead"
    )
    fmu.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key (repeatable)"
    )
    fmu.add_argument("--fmi-version", type=int, choices=[2, 3], default=2, help="FMI 2.0 (default) or FMI 3.0")
    fmu.set_defaults(func=_export_fmu)
    controller = commands.add_parser(
        "export-controller",
        help="write a config's pipeline as a real-time C library (caller-owned memory, four calls, a manifest)",
    )
    controller.add_argument("config", help="config file or shipped config name")
    controller.add_argument("-o", "--output", required=True, help="the folder to write")
    controller.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key (repeatable)"
    )
    controller.add_argument(
        "--ros2-control",
        action="store_true",
        help="add a ROS 2 (Jazzy) ros2_control controller package around it, in OUTPUT/ros2/ (docs/deployment.md)",
    )
    controller.set_defaults(func=_export_controller)
    bench = commands.add_parser(
        "bench-controller", help="time 10^6 do_step calls of an exported controller (into its manifest.json)"
    )
    bench.add_argument("folder", help="a folder written by tarek export-controller")
    bench.set_defaults(func=_bench_controller)
    cosim = commands.add_parser("cosim", help="export pipeline and plant FMUs and co-simulate them with fmpy")
    cosim.add_argument("config", help="config file or shipped config name")
    cosim.add_argument("--out", help="output folder (default: results/<config name>_cosim)")
    cosim.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key (repeatable)"
    )
    cosim.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    cosim.add_argument("--quiet", action="store_true", help="no progress bar")
    cosim.add_argument(
        "--fmi-version", type=int, default=2, choices=(2, 3), help="export and couple FMI 2.0 (default) or 3.0 FMUs"
    )
    cosim.set_defaults(func=_cosim)
    rep = commands.add_parser(
        "reproduce", help="regenerate docs/reproduction.md and its figures from the chapter VII configs"
    )
    rep.add_argument("--out", default="docs", help="folder for reproduction.md and figures/ (default: docs)")
    rep.set_defaults(func=_reproduce)
    sw = commands.add_parser(
        "sweep", help="run a parameter sweep or Monte Carlo study on Dask: runs.parquet, sweep.json, plots"
    )
    sw.add_argument("sweep", help="sweep file or shipped sweep name (e.g. configs/sweep_ch7_payload.yaml)")
    sw.add_argument("--out", help="output folder (default: results/<sweep name>); an existing one is resumed")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:port)")
    sw.add_argument("--workers", type=int, help="processes of the local cluster (default: one per core)")
    sw.add_argument(
        "--run-timeout",
        type=float,
        metavar="SECONDS",
        help="a run that takes longer is a failed row and its worker is restarted "
        "(default: 600 s + 100 us per plant step, duration / plant_step_s)",
    )
    sw.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_sweep)
    tune = commands.add_parser(
        "tune",
        help="propose per-joint gains for a config's controller from the model, the control rate and the noise; "
        "print them and (-o) write the config with them",
    )
    tune.add_argument("config", help="config file or shipped config name")
    tune.add_argument("-o", "--output", help="write the config with the proposed gains to this YAML file")
    tune.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key (repeatable)"
    )
    tune.add_argument(
        "--bandwidth-hz",
        type=float,
        help="PID and pd_gravity: the closed-loop bandwidth asked (the rules' limits still apply)",
    )
    tune.add_argument(
        "--damping", type=float, default=1.0, help="PID and pd_gravity: the damping ratio zeta (default 1)"
    )
    tune.set_defaults(func=_tune)
    ident = commands.add_parser(
        "identify", help="identify the inertial (base) parameters of an arm from simulated or recorded data"
    )
    ident.add_argument(
        "config", help="identification config file or shipped name (e.g. configs/identify_ur5.yaml, identify_ur5)"
    )
    ident.add_argument(
        "--data",
        help="a log to identify from (replaces data.file; read with the config's data: columns, clock and "
        "gains); default: the config's, or simulate",
    )
    ident.add_argument("--out", help="output folder (default: results/<config name>)")
    ident.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key, e.g. --set simulation.torque_noise_nm=0.1 (repeatable)",
    )
    ident.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ident.add_argument("--quiet", action="store_true", help="no progress bar")
    ident.set_defaults(func=_identify)
    return parser


VERBOSE_HELP = "after an error's one line, print its details (e.g. every problem of a config)"


def error_lines(exc: TarekError, verbose: bool) -> list[str]:
    """What ``tarek`` prints for ``exc``: one ``tarek: error:`` line, then (``verbose``) its
    details, one per line; without ``verbose`` the line says that there are details."""
    head, *rest = str(exc).splitlines() or [""]
    details = list(exc.details) or rest
    if verbose or not details:
        return [f"tarek: error: {head}", *(f"  {line}" for line in details)]
    hint = ", run with --verbose for all" if exc.details else " (run with --verbose for the details)"
    return [f"tarek: error: {head}{hint}"]


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except TarekError as exc:
        print("\n".join(error_lines(exc, args.verbose)), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ntarek: interrupted", file=sys.stderr)
        return 130  # 128 + SIGINT, what a shell reports for an interrupted tool
    except BrokenPipeError:
        # the reader went away (tarek info ur5 | head -4): stop quietly, as Unix tools do; stdout is
        # pointed at /dev/null so that Python's final flush does not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a tool the pipe stopped


if __name__ == "__main__":
    sys.exit(main())
