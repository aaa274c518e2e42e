"""The ``odokit`` command.

Errors in what the user gave end the command with exit status 2 and one line on stderr,
``odokit: error: ...``; nothing else is printed to stderr and no traceback is shown. One
module per group of commands: :mod:`odokit.cli.models` (predict, simulate, reproduce,
tables, systematic, requirement) and :mod:`odokit.cli.data` (calibrate, dead-reckon,
ros-odometry, filter, plot, demo); heavy imports happen inside the commands.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence

from odokit.cli._shared import (
    CliError,
    _add_kelly_args,
    _add_motion_args,
    _count,
    _finite,
    _move,
    _Parser,
    _pose,
    _seed,
)
from odokit.cli.data import (
    _cmd_calibrate,
    _cmd_dead_reckon,
    _cmd_demo,
    _cmd_filter,
    _cmd_plot,
    _cmd_ros_odometry,
)
from odokit.cli.models import (
    _cmd_predict,
    _cmd_reproduce,
    _cmd_requirement,
    _cmd_simulate,
    _cmd_systematic,
    _cmd_tables,
)
from odokit.core.montecarlo import SimulationError
from odokit.errors import OdokitInputError

__all__ = ["build_parser", "main"]

PREDICT_EXAMPLE = """\
example (Chong & Kleeman Table 1, column II):
  odokit predict --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1
  odokit predict --wheel-base 0.4 --move 1,1 --move -0.2,0.2 --cov0-diag 1e-4,1e-4,1e-3 --json
"""


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="odokit",
        description="Wheeled-robot odometry and its errors.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="run `odokit COMMAND --help` for a command's options and an example",
    )
    from odokit import __version__

    parser.add_argument("--version", action="version", version=f"odokit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    p = sub.add_parser(
        "predict",
        help="pose and covariance after a sequence of wheel moves",
        description="Pose and first-order covariance after a sequence of constant-curvature "
        "moves (Chong & Kleeman 1997 eqs. 21-28, or the classical model of eqs. 1-3).",
        epilog=PREDICT_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_motion_args(p)
    p.add_argument(
        "--model",
        choices=["first-order", "classical", "kelly", "exact"],
        default="first-order",
        help="first-order: Chong & Kleeman's wheel-noise model (default); classical: "
        "rotation then translation with uncorrelated errors; kelly: Kelly's general "
        "solution with the sources below; exact: the wheel-noise model's exact mean and "
        "covariance (no linearization)",
    )
    _add_kelly_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_predict)
    sy = sub.add_parser(
        "systematic",
        help="pose error caused by parameter errors, and its sensitivities",
        description="First-order pose error (true minus odometry) at the end of the moves "
        "caused by systematic parameter errors, by Kelly's transition matrix, and "
        "d(pose)/d(parameter). Scale errors are fractions (the wheel truly travels (1 + e) "
        "times the computed distance), the wheel-base error is in m (true minus nominal), "
        "the gyro bias in rad/s (reading minus true rate; needs --speed).",
        epilog="example:\n  odokit systematic --wheel-base 0.4 --move 2,2 --move -0.31,0.31 "
        "--left-scale-error 0.002 --wheel-base-error 0.001 --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sy.add_argument("--robot", metavar="FILE", default=None, help="robot TOML (wheel base)")
    sy.add_argument("--wheel-base", type=_finite, default=None, help="wheel base B, m")
    sy.add_argument("--move", type=_move, action="append", required=True, metavar="L,R")
    sy.add_argument("--pose0", type=_pose, default=[0.0, 0.0, 0.0], metavar="x,y,theta")
    sy.add_argument("--left-scale-error", type=_finite, default=0.0, metavar="E")
    sy.add_argument("--right-scale-error", type=_finite, default=0.0, metavar="E")
    sy.add_argument("--wheel-base-error", type=_finite, default=0.0, metavar="M")
    sy.add_argument("--gyro-bias", type=_finite, default=0.0, metavar="RAD_S")
    sy.add_argument("--speed", type=_finite, default=None, metavar="V", help="m/s")
    sy.add_argument("--json", action="store_true")
    sy.set_defaults(func=_cmd_systematic)
    rq = sub.add_parser(
        "requirement",
        help="how good must the sensors be for a required final accuracy",
        description="Scale the noise budget (the predict flags) so the final error meets one "
        "bound exactly: prints the variance scale and the resulting parameters.",
        epilog="example:\n  odokit requirement --wheel-base 0.4 --k-left 0.003 --k-right 0.002 "
        "--move 3,1 --max-ellipse-95 0.005 --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_motion_args(rq)
    _add_kelly_args(rq, heading=False)
    g = rq.add_mutually_exclusive_group(required=True)
    g.add_argument("--max-std-x", type=_finite, metavar="M")
    g.add_argument("--max-std-y", type=_finite, metavar="M")
    g.add_argument("--max-std-theta", type=_finite, metavar="RAD")
    g.add_argument(
        "--max-ellipse-95",
        type=_finite,
        metavar="M",
        help="semi-major axis of the 95%% position ellipse",
    )
    rq.add_argument("--json", action="store_true")
    rq.set_defaults(func=_cmd_requirement)
    sm = sub.add_parser(
        "simulate",
        help="Monte Carlo of the wheel-noise model along a sequence of moves",
        description="Monte Carlo of Chong & Kleeman's wheel-noise model: each move split into "
        "partitions, each partition's wheel distances perturbed (variance k^2 |d|) and "
        "integrated as an exact arc. Identical for a given seed whatever --workers.",
        epilog="example (Chong & Kleeman Table 1, column II, at the paper's size):\n"
        "  odokit simulate --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1 \\\n"
        "                  --runs 10000 --partitions 10000 --seed 1 --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_motion_args(sm)
    sm.add_argument("--runs", type=_count, required=True, metavar="M", help="simulated runs")
    sm.add_argument("--partitions", type=_count, required=True, metavar="N", help="parts per move")
    sm.add_argument("--seed", type=_seed, required=True, metavar="S", help="integer seed >= 0")
    sm.add_argument("--workers", type=_count, default=None, metavar="W", help="processes")
    sm.add_argument("--json", action="store_true", help="print one JSON object")
    sm.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    sm.set_defaults(func=_cmd_simulate)
    rp = sub.add_parser(
        "reproduce",
        help="recompute a paper's tables, theory and simulation",
        description="Recompute Chong & Kleeman 1997 Tables 1-7, theory and Monte Carlo, beside "
        "the printed values, each difference in Monte Carlo standard errors; writes "
        "Markdown and CSV.",
        epilog="example:\n  odokit reproduce chong-kleeman-1997 --quick --out results",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    rp.add_argument("paper", choices=["chong-kleeman-1997"])
    rp.add_argument("--quick", action="store_true", help="1000 runs x 1000 partitions")
    rp.add_argument("--runs", type=_count, default=None, help="default 10000 (1000 with --quick)")
    rp.add_argument("--partitions", type=_count, default=None, help="default 10000 (1000 quick)")
    rp.add_argument("--seed", type=_seed, default=1997)
    rp.add_argument("--workers", type=_count, default=None)
    rp.add_argument("--out", default="odokit-reproduce", help="output folder (created)")
    rp.add_argument("--force", action="store_true", help="overwrite existing output files")
    rp.set_defaults(func=_cmd_reproduce)
    cal = sub.add_parser(
        "calibrate",
        help="calibrate systematic (umbmark, trajectory) or random (noise) odometry errors",
        description="Calibrate from runs with ground truth: UMBmark from square runs in both "
        "senses; trajectory calibration (weighted least squares over windows of whole "
        "runs) of both wheel diameters and the wheel base; or a maximum-likelihood fit of "
        "k_left, k_right to repeated runs (each folder and sense one group; give the "
        "calibrated parameters). Nominal parameters default to the OptiOdom metadata.",
        epilog="examples:\n"
        "  odokit calibrate umbmark --optiodom data/square/231220200029 --side 1.7 --json\n"
        "  odokit calibrate trajectory --csv run1.csv run2.csv --wheel-base 0.2 \\\n"
        "      --left-diameter 0.084 --right-diameter 0.084 --ticks-per-rev 2796.8\n"
        "plain CSV runs: a header with t,x,y,theta,ticks_left,ticks_right (ticks as "
        "increments, ground truth relative to the start)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cal.add_argument("method", choices=["umbmark", "trajectory", "noise"])
    src = cal.add_mutually_exclusive_group(required=True)
    src.add_argument("--optiodom", nargs="+", metavar="DIR", help="OptiOdom set folders")
    src.add_argument("--csv", nargs="+", metavar="FILE", help="plain CSV runs (see below)")
    cal.add_argument(
        "--robot",
        metavar="FILE",
        default=None,
        help="robot TOML with the nominal parameters (flags override it)",
    )
    cal.add_argument("--wheel-base", type=_finite, default=None, metavar="B")
    cal.add_argument("--left-diameter", type=_finite, default=None, metavar="D")
    cal.add_argument("--right-diameter", type=_finite, default=None, metavar="D")
    cal.add_argument("--ticks-per-rev", type=_finite, default=None, metavar="T")
    cal.add_argument(
        "--side",
        type=_finite,
        default=None,
        metavar="S",
        help="UMBmark square side, m (default: metadata, else from the runs)",
    )
    cal.add_argument(
        "--window",
        type=_count,
        default=40,
        metavar="N",
        help="trajectory: samples per window (default 40)",
    )
    cal.add_argument(
        "--write-robot",
        metavar="FILE",
        default=None,
        help="write the calibrated robot description (TOML)",
    )
    cal.add_argument("--force", action="store_true", help="overwrite --write-robot FILE")
    cal.add_argument("--json", action="store_true")
    cal.set_defaults(func=_cmd_calibrate)
    d = sub.add_parser(
        "tables",
        help="recompute Chong & Kleeman's Tables 1-7 (theory) beside the printed values",
        description="Recompute every 'Theory' cell of Chong & Kleeman's Tables 1-7 and print "
        "it beside the paper's value.",
        epilog="example:\n  odokit tables",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d.set_defaults(func=_cmd_tables)
    pl = sub.add_parser(
        "plot",
        help="figures: ellipses along a path, covariance over time, UMBmark, Monte Carlo",
        description="Draw one figure to a PNG (needs the extra: pip install 'odokit[plot]'). "
        "path / covariance: a CSV encoder log with --robot (ellipses along the path, the "
        "covariance elements over time); umbmark / trajectories: OptiOdom sets (end points "
        "and centres of gravity before and after UMBmark; nominal and calibrated paths "
        "against the ground truth); montecarlo: the predict flags with --runs, "
        "--partitions, --seed (simulated end points against the predicted ellipse).",
        epilog="examples:\n  odokit plot path log.csv --robot robot.toml -o path.png\n"
        "  odokit plot umbmark --optiodom DIR DIR -o umbmark.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pl.add_argument("kind", choices=["path", "covariance", "umbmark", "trajectories", "montecarlo"])
    pl.add_argument("log", nargs="?", default=None, help="CSV encoder log (path, covariance)")
    pl.add_argument("--robot", metavar="FILE", default=None)
    pl.add_argument("--optiodom", nargs="+", metavar="DIR", default=None)
    pl.add_argument("--wheel-base", type=_finite, default=None)
    pl.add_argument("--k-left", type=_finite, default=0.0)
    pl.add_argument("--k-right", type=_finite, default=0.0)
    pl.add_argument("--move", type=_move, action="append", metavar="L,R", default=None)
    pl.add_argument("--runs", type=_count, default=2000)
    pl.add_argument("--partitions", type=_count, default=200)
    pl.add_argument("--seed", type=_seed, default=1)
    pl.add_argument("-o", "--output", required=True, metavar="PNG")
    pl.add_argument("--force", action="store_true")
    pl.set_defaults(func=_cmd_plot)
    fl = sub.add_parser(
        "filter",
        help="an EKF over an encoder log with absolute fixes; consistency figures",
        description="Run the extended Kalman filter over a CSV encoder log (t, ticks_left, "
        "ticks_right; optional ground truth gt_x, gt_y, gt_theta), predicting with odokit's "
        "odometry and covariance and correcting with the fixes of a CSV (t,x,y,theta,"
        "var_x,var_y,var_theta; leave theta and var_theta empty for a position-only fix). "
        "Writes the filtered trajectory (.csv, .npz, .tum). With --json, prints the "
        "normalized estimation error squared against the ground truth when present.",
        epilog="example:\n  odokit filter log.csv --robot robot.toml --fixes fixes.csv "
        "-o filtered.csv --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    fl.add_argument("log")
    fl.add_argument("--robot", required=True, metavar="FILE")
    fl.add_argument("--fixes", required=True, metavar="FIXES")
    fl.add_argument("-o", "--output", required=True, metavar="OUT")
    fl.add_argument("--force", action="store_true")
    fl.add_argument("--json", action="store_true")
    fl.set_defaults(func=_cmd_filter)
    dm = sub.add_parser(
        "demo",
        help="the whole story on the bundled real robot: writes a report",
        description="Dead reckoning with covariance, UMBmark and trajectory calibration, the "
        "noise fit and validation on held-out runs of the bundled real robot, and a quick "
        "reproduction of the paper's tables; writes Markdown with PNG figures.",
        epilog="example:\n  odokit demo --out odokit-report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    dm.add_argument("--out", default="odokit-report", help="report folder")
    dm.add_argument("--force", action="store_true", help="overwrite an existing report")
    dm.set_defaults(func=_cmd_demo)
    dk = sub.add_parser(
        "dead-reckon",
        help="a whole encoder log to a trajectory with covariance (CSV, NPZ or TUM)",
        description="Dead-reckon a CSV encoder log (header line; columns t, ticks_left, "
        "ticks_right as increments, or distances with --distances, or cumulative counts "
        "with --cumulative) in bounded memory, chunk by chunk. Output by extension: .csv "
        "(t,x,y,theta and six covariance entries), .npz, .tum (for evo).",
        epilog="example:\n  odokit dead-reckon log.csv --robot robot.toml -o trajectory.csv",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    dk.add_argument("log")
    dk.add_argument("--robot", required=True, metavar="FILE", help="robot TOML")
    dk.add_argument("-o", "--output", required=True, metavar="OUT")
    dk.add_argument("--time-column", default="t")
    dk.add_argument("--left-column", default=None)
    dk.add_argument("--right-column", default=None)
    dk.add_argument("--distances", action="store_true", help="columns are metres")
    dk.add_argument("--cumulative", action="store_true", help="ticks are cumulative counts")
    dk.add_argument("--pose0", type=_pose, default=[0.0, 0.0, 0.0], metavar="x,y,theta")
    dk.add_argument("--chunk-rows", type=_count, default=100_000)
    dk.add_argument("--force", action="store_true", help="overwrite the output")
    dk.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    dk.set_defaults(func=_cmd_dead_reckon)
    ro = sub.add_parser(
        "ros-odometry",
        help="JointState bag in, nav_msgs/Odometry bag with propagated covariance out",
        description="Read the wheel joints of sensor_msgs/JointState messages from a ROS 1 "
        "or ROS 2 bag, dead-reckon them with covariance, write nav_msgs/Odometry (pose "
        "covariance x, y, yaw from odokit; z, roll, pitch unobserved). OUT ending in .bag "
        "is ROS 1, otherwise a ROS 2 bag folder. Needs the extra: pip install 'odokit[ros]'.",
        epilog="example:\n  odokit ros-odometry in.bag out.bag --robot robot.toml "
        "--left-joint wheel_left_joint --right-joint wheel_right_joint",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ro.add_argument("input")
    ro.add_argument("output")
    ro.add_argument("--robot", required=True, metavar="FILE")
    ro.add_argument("--left-joint", default="left_wheel_joint")
    ro.add_argument("--right-joint", default="right_wheel_joint")
    ro.add_argument("--topic", default=None, help="JointState topic (default: any)")
    ro.add_argument("--odom-topic", default="/odom")
    ro.add_argument("--force", action="store_true")
    ro.set_defaults(func=_cmd_ros_odometry)
    return parser


def _apply_robot_file(args: argparse.Namespace) -> None:
    """Fill --wheel-base, --k-left, --k-right (and calibrate's nominal parameters) from
    --robot FILE where the flags were not given; commands that need them check them."""
    robot_path = getattr(args, "robot", None)
    has_geometry = hasattr(args, "wheel_base")
    if robot_path is not None and has_geometry:
        from odokit.io.robot_file import read_robot

        rf = read_robot(robot_path)
        defaults = {
            "wheel_base": rf.robot.wheel_base,
            "k_left": rf.noise.k_left,
            "k_right": rf.noise.k_right,
            "left_diameter": rf.robot.left_diameter,
            "right_diameter": rf.robot.right_diameter,
            "ticks_per_rev": rf.robot.ticks_per_rev,
        }
        for k, v in defaults.items():
            if hasattr(args, k) and getattr(args, k) is None:
                setattr(args, k, v)
    if has_geometry and args.command in ("predict", "simulate", "requirement", "systematic"):
        if args.wheel_base is None:
            raise CliError(f"odokit {args.command}: give --wheel-base B or --robot FILE")
        for k in ("k_left", "k_right"):
            if hasattr(args, k) and getattr(args, k) is None:
                setattr(args, k, 0.0)


def _attach_negative_values(argv: list[str]) -> list[str]:
    """``--move -0.5,0.5`` -> ``--move=-0.5,0.5``: argparse takes a leading ``-`` followed by
    anything but a plain number for an option, and moves backward are negative."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if a.startswith("--") and "=" not in a and re.match(r"-[0-9.]", nxt):
            out.append(f"{a}={nxt}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``odokit`` console script; returns the exit status."""
    parser = build_parser()
    argv = _attach_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
        _apply_robot_file(args)
        status: int = args.func(args)
        return status
    except (CliError, OdokitInputError) as exc:
        msg = " ".join(str(exc).split())
        print(f"odokit: error: {msg}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"odokit: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("odokit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # pragma: no cover - e.g. `odokit demo | head`
        return 0
