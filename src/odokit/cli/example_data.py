"""``odokit example-data DIR``: a small example from a bundled real run."""

from __future__ import annotations

import argparse
import json

from odokit.cli._options import Parents, Subparsers, add_command

NAME = "example-data"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="write a small example (log, fixes, robot file, ROS 2 bag) from a real run",
        description="Write into DIR an example made from a bundled real run (OptiOdom, "
        "MIT): log.csv (encoder ticks), fixes.csv (ground-truth pose fixes every 5 s), "
        "robot.toml (geometry and wheel noise) and joint_states/ (a ROS 2 JointState bag; "
        "needs the extra ros), so that the README's commands run on it.",
        epilog="example:\n  odokit example-data example\n"
        "  odokit dead-reckon example/log.csv --robot example/robot.toml -o traj.csv",
        parents=[parents.force, parents.json],
    )
    p.add_argument("directory", metavar="DIR", help="a new (or empty) folder")
    return p


def run(args: argparse.Namespace) -> int:
    from odokit.io.example_data import write_example

    ex = write_example(args.directory, force=args.force)
    files = {
        "log": str(ex.log),
        "fixes": str(ex.fixes),
        "robot": str(ex.robot),
        "bag": None if ex.bag is None else str(ex.bag),
    }
    if args.json:
        print(json.dumps({"run": ex.run, "samples": ex.samples, **files}))
        return 0
    print(f"wrote an example of {ex.samples} samples (real run {ex.run}) to {ex.directory}:")
    for k, v in files.items():
        print(f"  {k:6s} {v if v is not None else '(not written: pip install odokit[ros])'}")
    return 0
