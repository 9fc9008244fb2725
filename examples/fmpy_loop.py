"""Co-simulate tarek's pipeline FMU and plant FMU with a hand-written fmpy master loop.

Usage: python examples/fmpy_loop.py [CONFIG] [--duration SECONDS] [--folder FMU_FOLDER]

Builds both FMUs of the config (default ch7_smfc) with ``tarek export-fmu`` (here through
``tarek.fmu.build_fmu``), then runs the plain FMI 2.0 loop any master runs: at each
communication point t_k (the control period), plant outputs q, v -> pipeline inputs
q_meas, v_meas -> pipeline doStep -> pipeline output tau -> plant input tau -> plant doStep.
The pipeline evaluates the config's trajectory itself (use_reference_inputs = false).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tarek.config import load_config
from tarek.fmu import build_fmu


def open_fmu(path: Path):
    description = read_model_description(str(path))
    folder = extract(str(path))
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=folder,
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName=path.stem,
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    refs = {v.name: v.valueReference for v in description.modelVariables}
    return slave, refs, folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default="ch7_smfc")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--folder", default="fmu")
    args = parser.parse_args()

    config, _ = load_config(args.config)
    period = 1.0 / config.control_rate_hz
    pipeline, p_refs, p_dir = open_fmu(build_fmu(args.config, args.folder))
    plant, q_refs, q_dir = open_fmu(build_fmu(args.config, args.folder, plant=True))
    n = sum(1 for name in q_refs if name.startswith("q["))
    names = lambda base: [f"{base}[{i + 1}]" for i in range(n)]  # noqa: E731

    steps = int(round(args.duration / period))
    for k in range(steps):
        t = k * period
        q = plant.getReal([q_refs[x] for x in names("q")])
        v = plant.getReal([q_refs[x] for x in names("v")])
        pipeline.setReal([p_refs[x] for x in names("q_meas")], q)
        if "v_meas[1]" in p_refs:  # pipelines without an estimator take measured velocities
            pipeline.setReal([p_refs[x] for x in names("v_meas")], v)
        pipeline.doStep(currentCommunicationPoint=t, communicationStepSize=period)
        tau = pipeline.getReal([p_refs[x] for x in names("tau")])
        plant.setReal([q_refs[x] for x in names("tau")], tau)
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=period)
    q = plant.getReal([q_refs[x] for x in names("q")])
    print(
        f"{args.config}: {steps} steps of {period:g} s; final q = {[round(x, 6) for x in q]} rad, tau = "
        f"{[round(x, 4) for x in tau]} N m"
    )
    for slave, folder in ((pipeline, p_dir), (plant, q_dir)):
        slave.terminate()
        slave.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
