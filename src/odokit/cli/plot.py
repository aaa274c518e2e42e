"""``odokit plot``: figures of ellipses along a path, covariance, UMBmark, Monte Carlo."""

from __future__ import annotations

import argparse
from typing import Any

from odokit.cli._inputs import Progress, flag_noise
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    apply_robot_file,
    count,
    log_columns,
    log_options,
    move,
    refuse_overwrite,
    runs,
    seed,
    show_progress,
)

NAME = "plot"

KINDS = ("path", "covariance", "umbmark", "trajectories", "montecarlo")


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="figures: ellipses along a path, covariance over time, UMBmark, Monte Carlo",
        description="Draw one figure to a PNG (needs the extra: pip install 'odokit[plot]'). "
        "path / covariance: a CSV encoder log with --robot (ellipses along the path, the "
        "covariance elements over time); umbmark / trajectories: OptiOdom sets (end points "
        "and centres of gravity before and after UMBmark; nominal and calibrated paths "
        "of held-out runs against the ground truth: the runs of --held-out DIR, else of the "
        "last of several sets, else the last run, the others calibrating); montecarlo: "
        "the predict flags with --runs, --partitions, --seed (simulated end points "
        "against the predicted ellipse).",
        epilog="examples:\n  odokit plot path log.csv --robot robot.toml -o path.png\n"
        "  odokit plot umbmark --optiodom DIR DIR -o umbmark.png",
        parents=[
            parents.robot,
            parents.noise,
            parents.output,
            parents.progress,
            log_options(),
        ],
    )
    p.add_argument("kind", choices=KINDS)
    p.add_argument("log", nargs="?", default=None, help="CSV encoder log (path, covariance)")
    p.add_argument(
        "--optiodom", nargs="+", metavar="DIR", default=None, help="OptiOdom set folders"
    )
    p.add_argument(
        "--held-out",
        nargs="+",
        metavar="DIR",
        default=None,
        help="trajectories: OptiOdom sets to draw, not used for calibration",
    )
    p.add_argument(
        "--move",
        type=move,
        action="append",
        metavar="L,R",
        default=None,
        help="montecarlo: left and right wheel distances of a move, m; repeat for a path",
    )
    p.add_argument(
        "--runs", type=runs, default=2000, help="montecarlo: simulated runs (default 2000)"
    )
    p.add_argument(
        "--partitions", type=count, default=200, help="montecarlo: parts per move (default 200)"
    )
    p.add_argument("--seed", type=seed, default=1, help="montecarlo: integer seed >= 0")
    return p


def run(args: argparse.Namespace) -> int:
    from odokit import plot as P
    from odokit.io.outputs import atomic_file

    out = refuse_overwrite(args.output, args.force, kind="figure", inputs=(args.log, args.robot))
    apply_robot_file(args, needs_noise=args.kind not in ("umbmark", "trajectories"))
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    try:
        if args.kind in ("path", "covariance"):
            _plot_log(ax, args)
        elif args.kind in ("umbmark", "trajectories"):
            _plot_optiodom(ax, args)
        else:
            _plot_montecarlo(ax, args)
        with atomic_file(out, "wb", force=args.force, kind="figure") as fh:
            P.save_figure(fig, fh, format=out.suffix.lower()[1:])  # FIGURE_DPI
    finally:
        plt.close(fig)
    print(f"wrote {out}")
    return 0


def _plot_log(ax: Any, args: argparse.Namespace) -> None:
    from odokit import plot as P
    from odokit.io.log_odometry import dead_reckon_history
    from odokit.io.robot_file import read_robot

    if args.log is None or args.robot is None:
        raise CliError(f"plot {args.kind} needs a LOG and --robot FILE")
    rf = read_robot(args.robot)
    # the wheel noise of the flags (the file's beside them), the file's SlipNoise and its
    # [systematic] (none with --no-noise)
    systematic = None if getattr(args, "no_noise", False) else rf.systematic
    r = dead_reckon_history(
        args.log, rf.robot, flag_noise(args), log_columns(args), limits=rf.limits,
        systematic=systematic,
    )  # fmt: skip
    if args.kind == "path":
        P.plot_path_ellipses(ax, r.poses, r.covs, every=max(1, (r.t.size - 1) // 12))
    else:
        P.plot_covariance_elements(ax, r.t, r.covs)


def _plot_optiodom(ax: Any, args: argparse.Namespace) -> None:
    from odokit import plot as P
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark
    from odokit.core.kinematics import integrate
    from odokit.io.optiodom import read_set

    if not args.optiodom:
        raise CliError(f"plot {args.kind} needs --optiodom DIR [DIR ...]")
    sets = [read_set(d) for d in args.optiodom]
    robot = sets[0].robot()
    runs = [x for st in sets for x in st.runs]
    if args.kind == "umbmark":
        res = umbmark(runs, robot, side=sets[0].side)
        by = {sn: [x for x in runs if x.sense == sn] for sn in ("cw", "ccw")}
        P.plot_umbmark(
            ax,
            {k: endpoint_errors(v, robot) for k, v in by.items()},
            {k: endpoint_errors(v, res.robot) for k, v in by.items()},
        )
        return
    fit, held = held_out_split(args, sets)
    cal = calibrate_trajectory(fit, robot).robot
    shown = []
    for run in held:
        paths = {}
        for name, rb in (("nominal", robot), ("calibrated", cal)):
            a, b = run.wheel_distances(rb)
            paths[name] = integrate(a, b, rb.wheel_base)
        shown.append((run.gt, paths))
    title = f"{len(held)} held-out run(s); trajectory calibration on {len(fit)} others"
    P.plot_held_out(ax, shown, title=title)


def held_out_split(args: argparse.Namespace, sets: list[Any]) -> tuple[list[Any], list[Any]]:
    """The runs that calibrate and the held-out runs drawn: those of ``--held-out``, else
    the last set's when there are several, else the last run."""
    from odokit.io.optiodom import read_set

    runs = [x for st in sets for x in st.runs]
    if args.held_out:
        return runs, [x for d in args.held_out for x in read_set(d).runs]
    if len(sets) > 1:
        return [x for st in sets[:-1] for x in st.runs], list(sets[-1].runs)
    if len(runs) < 2:
        raise CliError("plot trajectories needs two runs or more (one is held out)")
    return runs[:-1], runs[-1:]


def _plot_montecarlo(ax: Any, args: argparse.Namespace) -> None:
    from odokit import plot as P
    from odokit.cli._motion import wheel_moves
    from odokit.core.dead_reckoning import dead_reckon
    from odokit.core.montecarlo import simulate

    if not args.move or args.wheel_base is None:
        raise CliError("plot montecarlo needs --wheel-base and --move L,R")
    wheels = (*wheel_moves(args), args.wheel_base, args.k_left, args.k_right)
    th = dead_reckon(*wheels)
    with Progress(show_progress(args), args.runs, unit="run", desc="plot montecarlo") as bar:
        sim = simulate(
            *wheels,
            runs=args.runs,
            partitions=args.partitions,
            seed=args.seed,
            progress=bar.advance_to(),
        )
    P.plot_simulated_endpoints(ax, sim.samples, th.pose, th.cov)
