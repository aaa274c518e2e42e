"""``odokit dead-reckon``: a whole encoder log to a trajectory with covariance."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._inputs import Progress, add_counter_bits, robot_and_noise
from odokit.cli._options import CliError, Parents, Subparsers, add_command, count, show_progress

if TYPE_CHECKING:
    from pathlib import Path

NAME = "dead-reckon"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="a whole encoder log to a trajectory with covariance (CSV, NPZ or TUM)",
        description="Dead-reckon a CSV encoder log (header line; columns t, ticks_left, "
        "ticks_right as increments, or distances with --distances, or cumulative counts "
        "with --cumulative) in bounded memory, chunk by chunk. Output by extension: .csv "
        "(t,x,y,theta and six covariance entries), .npz, .tum (for evo).",
        epilog="example (on a real run shipped with odokit, written by example-data):\n"
        "  odokit example-data example\n"
        "  odokit dead-reckon example/log.csv --robot example/robot.toml -o trajectory.csv\n"
        "a log of 16-bit counters: --cumulative --counter-bits 16",
        parents=[parents.robot_file, parents.output, parents.pose0, parents.progress],
    )
    p.add_argument("log", help="CSV encoder log")
    p.add_argument("--time-column", default="t", help="column of the times, s (default t)")
    p.add_argument("--left-column", default=None, help="left wheel column (default ticks_left)")
    p.add_argument("--right-column", default=None, help="right wheel column")
    p.add_argument("--distances", action="store_true", help="the wheel columns are m")
    p.add_argument("--cumulative", action="store_true", help="ticks are cumulative counts")
    add_counter_bits(p)
    p.add_argument(
        "--chunk-rows", type=count, default=100_000, help="rows read at a time (default 100000)"
    )
    return p


def run(args: argparse.Namespace) -> int:
    import os
    import sys

    import numpy as np

    from odokit.core.dead_reckoning import dead_reckon
    from odokit.core.engine import expect_samples
    from odokit.io.logs import LogColumns, iter_log_chunks
    from odokit.io.trajectories import TrajectoryWriter

    if args.counter_bits is not None and (args.distances or not args.cumulative):
        raise CliError("--counter-bits applies to --cumulative tick counts (not --distances)")
    robot, noise = robot_and_noise(args, NAME)
    kind = "d" if args.distances else "ticks"
    cols = LogColumns(
        args.time_column,
        args.left_column or f"{kind}_left",
        args.right_column or f"{kind}_right",
        args.distances,
        args.cumulative,
        args.counter_bits,
    )
    writer = TrajectoryWriter(args.output, force=args.force, inputs=(args.log, args.robot))
    shown = show_progress(args)
    total = log_rows(args.log) if shown else None  # in the rows it advances by
    bar = Progress(shown, total, unit="row", desc=NAME, unit_scale=True)
    pose = np.array(args.pose0, dtype=float)
    cov = np.zeros((3, 3))
    n = 0
    # about 24 bytes a row: a long log takes the compiled engine for every chunk
    rows = os.path.getsize(args.log) // 24 if os.path.isfile(args.log) else 0
    expect_samples(rows)
    # the engine is chosen now, by the log's size: the compiled formatting and parsing
    # load numba too, and must not switch a short log's chunks to the compiled engine
    engine = "auto" if "numba" in sys.modules else "numpy"
    writer.expect_rows(rows)  # a long log: compiled formatting (and parsing) with numba
    with bar, writer:  # the output appears only if every chunk was written
        for t, left, right in iter_log_chunks(args.log, cols, args.chunk_rows):
            dl, dr = (left, right) if args.distances else robot.wheel_distances(left, right)
            # the robot's whole error model: WheelNoise, plus SlipNoise when it has one
            r = dead_reckon(
                dl, dr, robot.wheel_base, pose0=pose, cov0=cov, noise=noise, engine=engine
            )
            writer.write(t, r.poses[1:], r.covs[1:])
            pose, cov = r.pose, r.cov
            n += t.shape[0]
            bar.update(t.shape[0])
    print(f"wrote {n} poses to {args.output}")
    return 0


def log_rows(path: str | Path) -> int | None:
    """The data rows of a log as :func:`odokit.io.logs.iter_log_chunks` yields them (the
    lines after the header that are not blank; a gzip log decompressed), the progress
    bar's total; None when the file cannot be read (the reading reports why)."""
    import gzip
    import zlib
    from pathlib import Path

    p = Path(path)
    if not p.is_file():  # a FIFO or a device: the reading refuses it
        return None
    try:
        with p.open("rb") as fh:
            gz = fh.read(2) == b"\x1f\x8b"
        with gzip.open(p, "rb") if gz else p.open("rb") as fh:
            fh.readline()  # the header
            n = 0
            while lines := fh.readlines(1 << 20):
                n += len(lines) - sum(map(bytes.isspace, lines))
    except (OSError, EOFError, zlib.error):
        return None
    return n
