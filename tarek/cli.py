"""The ``tarek`` command line."""

from __future__ import annotations

import argparse
import sys

from .errors import TarekError

__all__ = ["main"]


def _info(args: argparse.Namespace) -> None:
    from .base_parameters import base_parameters
    from .model import RobotModel

    robot = RobotModel.load(args.robot, locked_joints=args.lock)
    print(robot.describe())
    base = base_parameters(robot)
    values = base.from_standard(robot.standard_parameters())
    print(f"base inertial parameters ({base.count} of {10 * robot.n} standard):")
    width = max(len(name) for name in base.names)
    for name, value, expression in zip(base.names, values, base.expressions):
        print(f"  {name:<{width}} = {value: .6g}    ({expression})")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tarek", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="describe a robot: joints, masses, base inertial parameters")
    info.add_argument("robot", help="URDF path or example-robot-data name (e.g. urdf/two_link_arm.urdf, ur5)")
    info.add_argument("--lock", action="append", default=[], metavar="JOINT", help="lock a joint (repeatable)")
    info.set_defaults(func=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except TarekError as exc:
        print(f"tarek: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
