"""The ``odokit`` command.

Errors in what the user gave end the command with exit status 2 and one line on stderr,
``odokit: error: ...``; nothing else is printed to stderr and no traceback is shown.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from odokit.errors import OdokitInputError
from odokit.montecarlo import SimulationError

__all__ = ["main"]

PREDICT_EXAMPLE = """\
example (Chong & Kleeman Table 1, column II):
  odokit predict --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1
  odokit predict --wheel-base 0.4 --move 1,1 --move -0.2,0.2 --cov0-diag 1e-4,1e-4,1e-3 --json
"""


class CliError(Exception):
    """A usage error: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise CliError(f"{self.prog}: {message}")


def _floats(text: str, n: int | None, what: str) -> list[float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {what}, comma-separated numbers, got {text!r}"
        ) from None
    if n is not None and len(vals) != n:
        raise argparse.ArgumentTypeError(f"expected {what} ({n} numbers), got {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite numbers for {what}, got {text!r}")
    return vals


def _move(text: str) -> list[float]:
    return _floats(text, 2, "a move L,R (left and right wheel distances in m)")


def _pose(text: str) -> list[float]:
    return _floats(text, 3, "a pose x,y,theta")


def _diag(text: str) -> list[float]:
    return _floats(text, 3, "three variances vx,vy,vtheta")


def _cov9(text: str) -> list[float]:
    return _floats(text, 9, "a 3 x 3 covariance c11,c12,...,c33 in row-major order")


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return v


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {text!r}")
    return v


def _finite(text: str) -> float:
    return _floats(text, 1, "a number")[0]


def _add_motion_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        metavar="FILE",
        default=None,
        help="robot TOML: wheel base and noise constants (flags override it)",
    )
    p.add_argument("--wheel-base", type=_finite, default=None, help="wheel base B, m")
    p.add_argument("--k-left", type=_finite, default=None, help="left wheel noise k_L, m^1/2")
    p.add_argument("--k-right", type=_finite, default=None, help="right wheel noise k_R, m^1/2")
    p.add_argument(
        "--move",
        type=_move,
        action="append",
        required=True,
        metavar="L,R",
        help="one constant-curvature segment: left and right wheel distances, m "
        "(negative backward); repeat for a path",
    )
    p.add_argument("--pose0", type=_pose, default=[0.0, 0.0, 0.0], metavar="x,y,theta")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--cov0-diag", type=_diag, metavar="vx,vy,vtheta", help="initial variances")
    g.add_argument("--cov0", type=_cov9, metavar="c11,...,c33", help="initial covariance")


def _add_kelly_args(p: argparse.ArgumentParser, heading: bool = True) -> None:
    k = p.add_argument_group("Kelly error sources (--model kelly)")
    if heading:
        k.add_argument(
            "--heading",
            choices=["integrated", "direct"],
            default=None,
            help="integrated (default; gyro or wheels) or direct (compass)",
        )
    k.add_argument(
        "--encoder-alpha",
        type=_finite,
        default=0.0,
        metavar="A",
        help="distance noise sigma_vv = A |V|, A in m",
    )
    k.add_argument(
        "--gyro-density",
        type=_finite,
        default=0.0,
        metavar="G",
        help="gyro rate-noise density, rad^2/s (integrated heading)",
    )
    if heading:
        k.add_argument(
            "--compass-density",
            type=_finite,
            default=0.0,
            metavar="C",
            help="compass error spectral density, rad^2 s (direct heading)",
        )
    k.add_argument(
        "--speed",
        type=_finite,
        default=None,
        metavar="V",
        help="constant speed, m/s: turns path length into time",
    )


def _kelly_model(args: argparse.Namespace) -> object:
    from odokit.covariance.kelly import EncoderNoise, ErrorModel, GyroNoise, WheelRandomWalk

    sources: list[object] = []
    if args.k_left or args.k_right:
        sources.append(WheelRandomWalk(args.k_left, args.k_right))
    if args.encoder_alpha:
        sources.append(EncoderNoise(args.encoder_alpha))
    if args.gyro_density:
        sources.append(GyroNoise(args.gyro_density))
    return ErrorModel(tuple(sources))  # type: ignore[arg-type]


def _trajectory(args: argparse.Namespace) -> object:
    from odokit.covariance.kelly import Trajectory

    moves = np.array(args.move)
    timed = (
        args.gyro_density
        or getattr(args, "compass_density", 0.0)
        or getattr(args, "gyro_bias", 0.0)
    )
    if timed and args.speed is None:
        raise CliError("time-based sources (gyro, compass) need --speed V (m/s)")
    return Trajectory.from_wheels(
        moves[:, 0], moves[:, 1], args.wheel_base, args.pose0, speed=args.speed
    )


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


def _cov0(args: argparse.Namespace) -> np.ndarray | None:
    if args.cov0_diag is not None:
        return np.diag(args.cov0_diag)
    if args.cov0 is not None:
        return np.array(args.cov0).reshape(3, 3)
    return None


def _cmd_predict(args: argparse.Namespace) -> int:
    from odokit.covariance.classical import classical_predict
    from odokit.dead_reckoning import dead_reckon

    kelly_flags = (
        [f for f in ("encoder_alpha", "gyro_density", "compass_density") if getattr(args, f)]
        + (["heading"] if args.heading else [])
        + (["speed"] if args.speed is not None else [])
    )
    if args.model != "kelly" and kelly_flags:
        names = ", ".join("--" + f.replace("_", "-") for f in kelly_flags)
        raise CliError(f"{names}: needs --model kelly")
    moves = np.array(args.move)
    if args.model == "exact":
        from odokit.covariance.exact import exact_moments

        ex = exact_moments(
            moves[:, 0],
            moves[:, 1],
            args.wheel_base,
            args.k_left,
            args.k_right,
            pose0=args.pose0,
            cov0=_cov0(args),
        )
        _print_prediction(args, ex.mean, ex.cov)
        return 0
    if args.model == "kelly":
        r = _kelly_predict(args)
        _print_prediction(args, r.pose, r.cov)
        return 0
    fn = dead_reckon if args.model == "first-order" else classical_predict
    r = fn(
        moves[:, 0],
        moves[:, 1],
        args.wheel_base,
        args.k_left,
        args.k_right,
        pose0=args.pose0,
        cov0=_cov0(args),
    )
    _print_prediction(args, r.pose, r.cov)
    return 0


def _print_prediction(args: argparse.Namespace, pose: np.ndarray, cov: np.ndarray) -> None:
    if args.json:
        print(json.dumps({"pose": pose.tolist(), "cov": cov.tolist(), "model": args.model}))
    else:
        print(_summary(pose, cov, args.model))


def _kelly_predict(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from odokit.covariance.kelly import propagate, propagate_direct

    traj = _trajectory(args)
    if (args.heading or "integrated") == "direct":
        if args.gyro_density:
            raise CliError("--gyro-density applies to --heading integrated, not direct")
        return propagate_direct(
            traj,  # type: ignore[arg-type]
            args.encoder_alpha,
            args.compass_density,
            _cov0(args),
            k_left=args.k_left,
            k_right=args.k_right,
        )
    if args.compass_density:
        raise CliError("--compass-density applies to --heading direct")
    return propagate(traj, _kelly_model(args), _cov0(args))  # type: ignore[arg-type]


def _cmd_systematic(args: argparse.Namespace) -> int:
    from odokit.covariance.kelly import Trajectory
    from odokit.systematic import PARAMETERS, SystematicErrors, pose_error, sensitivities

    moves = np.array(args.move)
    if args.gyro_bias and args.speed is None:
        raise CliError("--gyro-bias needs --speed V (m/s) to turn path length into time")
    traj = Trajectory.from_wheels(
        moves[:, 0], moves[:, 1], args.wheel_base, args.pose0, speed=args.speed
    )
    errors = SystematicErrors(
        args.left_scale_error, args.right_scale_error, args.wheel_base_error, args.gyro_bias
    )
    names = PARAMETERS if args.speed is not None else PARAMETERS[:3]
    sens = {k: v[-1].tolist() for k, v in sensitivities(traj, names).items()}
    err = pose_error(traj, errors)[-1]
    if args.json:
        print(json.dumps({"pose_error": err.tolist(), "sensitivity": sens}))
        return 0
    print(
        f"pose error (true - odometry): dx {err[0]:.6g} m, dy {err[1]:.6g} m, "
        f"dtheta {err[2]:.6g} rad"
    )
    for k, v in sens.items():
        print(f"d pose / d {k:<12} [{v[0]: .6g}, {v[1]: .6g}, {v[2]: .6g}]")
    return 0


def _cmd_requirement(args: argparse.Namespace) -> int:
    from odokit.sizing import ellipse_95_semi_major, required_scale

    traj = _trajectory(args)
    r = required_scale(
        traj,  # type: ignore[arg-type]
        _kelly_model(args),  # type: ignore[arg-type]
        cov0=_cov0(args),
        max_std_x=args.max_std_x,
        max_std_y=args.max_std_y,
        max_std_theta=args.max_std_theta,
        max_ellipse_95=args.max_ellipse_95,
    )
    params = r.parameters()
    if args.json:
        print(json.dumps({"variance_scale": r.variance_scale, "parameters": params}))
        return 0
    std = np.sqrt(np.diag(r.cov))
    print(
        f"variance scale: {r.variance_scale:.6g} (standard deviations x "
        f"{math.sqrt(r.variance_scale):.6g})"
    )
    for k, v in params.items():
        print(f"  {k} = {v:.6g}")
    print(
        f"final std x {std[0]:.6g} m, y {std[1]:.6g} m, theta {std[2]:.6g} rad; "
        f"95% ellipse semi-major {ellipse_95_semi_major(r.cov):.6g} m"
    )
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from odokit.montecarlo import simulate

    moves = np.array(args.move)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    r = simulate(
        moves[:, 0],
        moves[:, 1],
        args.wheel_base,
        args.k_left,
        args.k_right,
        pose0=args.pose0,
        cov0=_cov0(args),
        runs=args.runs,
        partitions=args.partitions,
        seed=args.seed,
        workers=args.workers,
        progress=progress,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "mean": r.mean.tolist(),
                    "cov": r.cov.tolist(),
                    "runs": r.runs,
                    "partitions": r.partitions,
                    "seed": r.seed,
                }
            )
        )
        return 0
    print(
        _summary(
            r.mean,
            r.cov,
            f"Monte Carlo ({r.runs} runs x {r.partitions} partitions, "
            f"seed {r.seed}, engine {r.engine})",
        )
    )
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from odokit.reproduce import reproduce_chong_kleeman, to_csv, to_markdown

    runs = args.runs or (1000 if args.quick else 10_000)
    partitions = args.partitions or (1000 if args.quick else 10_000)
    out = Path(args.out)
    md_path, csv_path = out / "chong_kleeman_1997.md", out / "chong_kleeman_1997.csv"
    for p in (md_path, csv_path):
        if p.exists() and not args.force:
            raise CliError(f"{p} exists; pass --force to overwrite it")
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} exists and is not a folder")
    tty = sys.stderr.isatty()

    def note(msg: str) -> None:
        if tty:
            print(f"\r{msg:<40}", end="", file=sys.stderr, flush=True)

    rows, summary = reproduce_chong_kleeman(
        runs=runs, partitions=partitions, seed=args.seed, workers=args.workers, progress=note
    )
    if tty:
        print(file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    md_path.write_text(to_markdown(rows, summary))
    csv_path.write_text(to_csv(rows))
    print(f"wrote {md_path} and {csv_path} ({summary['seconds']} s)")
    return 0


def _num(v: object) -> float:
    if not isinstance(v, int | float):  # pragma: no cover - internal results are numbers
        raise CliError(f"expected a number, got {v!r}")
    return float(v)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from odokit.calibration.noise import fit_noise, group_from_runs
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark
    from odokit.io.optiodom import read_run_csv, read_set
    from odokit.robot import DiffDrive

    if args.write_robot and Path(args.write_robot).exists() and not args.force:
        raise CliError(f"{args.write_robot} exists; pass --force to overwrite it")
    groups: list[list[object]] = []
    side = args.side
    meta_robot = None
    if args.optiodom:
        for d in args.optiodom:
            st = read_set(d)
            meta_robot = meta_robot or st.robot()
            side = side if side is not None else st.side
            groups.append(list(st.runs))
    else:
        groups = [[read_run_csv(f)] for f in args.csv]
    given = {
        "wheel_base": args.wheel_base,
        "left_diameter": args.left_diameter,
        "right_diameter": args.right_diameter,
        "ticks_per_rev": args.ticks_per_rev,
    }
    if meta_robot is None:
        missing = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is None]
        if missing:
            raise CliError(f"plain CSV runs need {', '.join(missing)}")
        robot = DiffDrive(*(float(v) for v in given.values() if v is not None))
    else:
        robot = DiffDrive(
            *(v if v is not None else getattr(meta_robot, k) for k, v in given.items())
        )
    runs = [r for g in groups for r in g]
    if args.method == "umbmark":
        res: dict[str, object] = umbmark(runs, robot, side=side).as_dict()  # type: ignore[arg-type]
    elif args.method == "trajectory":
        res = calibrate_trajectory(runs, robot, window=args.window).as_dict()  # type: ignore[arg-type]
    else:
        ng = []
        for g in groups:
            for sense in ("cw", "ccw"):
                rs = [r for r in g if r.sense == sense]  # type: ignore[attr-defined]
                if rs:
                    ng.append(
                        group_from_runs(
                            endpoint_errors(rs, robot),  # type: ignore[arg-type]
                            [r.wheel_distances(robot) for r in rs],  # type: ignore[attr-defined]
                            robot.wheel_base,
                        )
                    )
        res = fit_noise(ng, gt_sigma=(1e-3, 1e-3, 2e-3)).as_dict()
    if args.write_robot:
        from odokit.io.robot_file import write_robot
        from odokit.robot import WheelNoise

        if args.method == "noise":
            write_robot(
                args.write_robot,
                robot,
                WheelNoise(_num(res["k_left"]), _num(res["k_right"])),
                force=args.force,
                comment="noise constants by odokit calibrate noise",
            )
        else:
            new = robot.with_parameters(
                wheel_base=_num(res["wheel_base"]),
                left_diameter=_num(res["left_diameter"]),
                right_diameter=_num(res["right_diameter"]),
            )
            write_robot(
                args.write_robot,
                new,
                force=args.force,
                comment=f"by odokit calibrate {args.method}",
            )
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k}: {v}")
    return 0


def _summary(pose: np.ndarray, cov: np.ndarray, model: str) -> str:
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))

    def corr(i: int, j: int) -> str:
        if std[i] == 0.0 or std[j] == 0.0:
            return "n/a"
        return f"{100.0 * cov[i, j] / (std[i] * std[j]):.3f}"

    wrapped = pose[2] % (2 * math.pi)
    return "\n".join(
        [
            f"model: {model}",
            f"mean x (m)          {pose[0]: .6g}",
            f"mean y (m)          {pose[1]: .6g}",
            f"mean theta (rad)    {pose[2]: .6g}   ({wrapped:.6g} mod 2 pi)",
            f"stddev x (m)        {std[0]: .5g}",
            f"stddev y (m)        {std[1]: .5g}",
            f"stddev theta (rad)  {std[2]: .5g}",
            f"corr x-theta (%)    {corr(0, 2)}",
            f"corr y-theta (%)    {corr(1, 2)}",
            f"corr x-y (%)        {corr(0, 1)}",
        ]
    )


def _cmd_tables(args: argparse.Namespace) -> int:
    from odokit.paper_tables import load_tables, theory_value

    cells = load_tables()
    print("Chong & Kleeman 1997, Tables 1-7, 'Theory' columns: printed vs odokit")
    print("(B = 0.4 m; difference in units of the last printed digit)\n")
    print(f"{'table':>5} {'col':>4} {'quantity':<12} {'printed':>12} {'odokit':>14} {'diff':>6}")
    worst = 0.0
    for c in cells:
        v = theory_value(c)
        diff = abs(v - c.printed) / c.last_digit
        flag = "" if c.status == "ok" else f"  [{c.status}]"
        if c.status == "ok":
            worst = max(worst, diff)
        print(
            f"{c.table:>5} {c.column:>4} {c.quantity:<12} {c.printed_text:>12} "
            f"{v:>14.7g} {diff:>6.2f}{flag}"
        )
    n_ok = sum(c.status == "ok" for c in cells)
    print(
        f"\n{n_ok} cells read cleanly agree to {worst:.2f} of a unit in the last printed digit;"
        f" {len(cells) - n_ok} cells are misprinted or imprecise in the paper (see the notes in"
        " odokit/data/chong_kleeman_1997_tables.csv)."
    )
    return 0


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


def _cmd_plot(args: argparse.Namespace) -> int:
    from odokit import plot as P

    out = Path(args.output)
    if out.exists() and not args.force:
        raise CliError(f"{out} exists; pass --force to overwrite it")
    plt = P._pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    if args.kind in ("path", "covariance"):
        from odokit.dead_reckoning import dead_reckon
        from odokit.io.logs import iter_log_chunks
        from odokit.io.robot_file import read_robot

        if args.log is None or args.robot is None:
            raise CliError(f"plot {args.kind} needs a LOG and --robot FILE")
        rf = read_robot(args.robot)
        chunks = list(iter_log_chunks(args.log))
        t = np.concatenate([c[0] for c in chunks])
        dl, dr = rf.robot.wheel_distances(
            np.concatenate([c[1] for c in chunks]), np.concatenate([c[2] for c in chunks])
        )
        r = dead_reckon(dl, dr, rf.robot.wheel_base, rf.noise.k_left, rf.noise.k_right)
        if args.kind == "path":
            P.plot_path_ellipses(ax, r.poses, r.covs, every=max(1, t.size // 12))
        else:
            P.plot_covariance_elements(ax, np.concatenate((t[:1], t)), r.covs)
    elif args.kind in ("umbmark", "trajectories"):
        from odokit.calibration.trajectory import calibrate_trajectory
        from odokit.calibration.umbmark import endpoint_errors, umbmark
        from odokit.io.optiodom import read_set
        from odokit.kinematics import integrate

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
        else:
            cal = calibrate_trajectory(runs, robot).robot
            paths = {}
            for name, rb in (("nominal", robot), ("calibrated", cal)):
                a, b = runs[0].wheel_distances(rb)
                paths[name] = integrate(a, b, rb.wheel_base)
            P.plot_trajectories(ax, runs[0].gt, paths)
    else:
        from odokit.dead_reckoning import dead_reckon
        from odokit.montecarlo import simulate

        if not args.move or args.wheel_base is None:
            raise CliError("plot montecarlo needs --wheel-base and --move L,R")
        m = np.array(args.move)
        th = dead_reckon(m[:, 0], m[:, 1], args.wheel_base, args.k_left, args.k_right)
        sim = simulate(
            m[:, 0],
            m[:, 1],
            args.wheel_base,
            args.k_left,
            args.k_right,
            runs=args.runs,
            partitions=args.partitions,
            seed=args.seed,
        )
        P.plot_simulated_endpoints(ax, sim.samples, th.pose, th.cov)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


def _read_fixes(path: str) -> list[object]:
    import csv

    from odokit.filter import Fix

    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise CliError(f"{p}: cannot read: {exc.strerror}") from exc
    need = {"t", "x", "y", "var_x", "var_y"}
    if not rows or not need <= set(rows[0]):
        raise CliError(f"{p}: expected a header with t,x,y,theta,var_x,var_y,var_theta")
    fixes: list[object] = []
    for i, r in enumerate(rows):
        try:
            full = bool(r.get("theta")) and bool(r.get("var_theta"))
            z = [float(r["x"]), float(r["y"])] + ([float(r["theta"])] if full else [])
            var = [float(r["var_x"]), float(r["var_y"])] + ([float(r["var_theta"])] if full else [])
            fixes.append(Fix(float(r["t"]), np.array(z), np.diag(var)))
        except ValueError as exc:
            raise CliError(f"{p}: row {i + 2}: {' '.join(str(exc).split())}") from None
    return fixes


def _cmd_filter(args: argparse.Namespace) -> int:
    import csv

    from odokit.consistency import CHI2_3DOF_95
    from odokit.filter import PoseEKF
    from odokit.io.logs import TrajectoryWriter
    from odokit.io.robot_file import read_robot

    rf = read_robot(args.robot)
    fixes = sorted(_read_fixes(args.fixes), key=lambda f: f.t)  # type: ignore[attr-defined]
    writer = TrajectoryWriter(args.output, force=args.force)
    p = Path(args.log)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise CliError(f"{p}: cannot read: {exc.strerror}") from exc
    if not rows or not {"t", "ticks_left", "ticks_right"} <= set(rows[0]):
        raise CliError(f"{p}: expected a header with t,ticks_left,ticks_right")
    has_gt = {"gt_x", "gt_y", "gt_theta"} <= set(rows[0])
    ekf = PoseEKF(rf.robot, rf.noise)
    cl = cr = 0
    ts, poses, covs, nees = [], [], [], []
    k = 0
    for i, r in enumerate(rows):
        try:
            t = float(r["t"])
            cl += round(float(r["ticks_left"]))
            cr += round(float(r["ticks_right"]))
        except ValueError:
            raise CliError(f"{p}: row {i + 2} is not numeric") from None
        ekf.update(t, cl, cr)
        if has_gt and i > 0:
            e = np.array([float(r["gt_x"]), float(r["gt_y"]), float(r["gt_theta"])]) - ekf.pose
            e[2] = math.remainder(e[2], 2 * math.pi)
            nees.append(float(e @ np.linalg.solve(ekf.cov + 1e-12 * np.eye(3), e)))
        while k < len(fixes) and fixes[k].t <= t:  # type: ignore[attr-defined]
            ekf.correct(fixes[k])  # type: ignore[arg-type]
            k += 1
        ts.append(t)
        poses.append(ekf.pose)
        covs.append(ekf.cov)
    writer.write(np.array(ts), np.array(poses), np.array(covs))
    writer.close()
    if args.json:
        out: dict[str, object] = {"samples": len(rows), "fixes_applied": k}
        if nees:
            v = np.array(nees)
            out |= {"nees_mean": float(v.mean()), "inside_95": float(np.mean(v <= CHI2_3DOF_95))}
        print(json.dumps(out))
    else:
        print(f"wrote {len(rows)} filtered poses to {args.output} ({k} fixes applied)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from odokit.report import write_report

    tty = sys.stderr.isatty()

    def note(msg: str) -> None:
        if tty:
            print(f"\r{msg:<50}", end="", file=sys.stderr, flush=True)

    path = write_report(args.out, force=args.force, note=note)
    if tty:
        print(file=sys.stderr)
    print(f"report written to {path}")
    return 0


def _cmd_dead_reckon(args: argparse.Namespace) -> int:
    import os

    from odokit.dead_reckoning import dead_reckon
    from odokit.io.logs import LogColumns, TrajectoryWriter, iter_log_chunks
    from odokit.io.robot_file import read_robot

    rf = read_robot(args.robot)
    robot, noise = rf.robot, rf.noise
    kind = "d" if args.distances else "ticks"
    cols = LogColumns(
        args.time_column,
        args.left_column or f"{kind}_left",
        args.right_column or f"{kind}_right",
        args.distances,
        args.cumulative,
    )
    writer = TrajectoryWriter(args.output, force=args.force)
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(
            total=os.path.getsize(args.log),
            unit="B",
            unit_scale=True,
            desc="dead-reckon",
            leave=False,
        )
    pose = np.array(args.pose0, dtype=float)
    cov = np.zeros((3, 3))
    n = 0
    try:
        for t, left, right in iter_log_chunks(args.log, cols, args.chunk_rows):
            if args.distances:
                dl, dr = left, right
            else:
                dl, dr = robot.wheel_distances(left, right)
            r = dead_reckon(
                dl, dr, robot.wheel_base, noise.k_left, noise.k_right, pose0=pose, cov0=cov
            )
            writer.write(t, r.poses[1:], r.covs[1:])
            pose, cov = r.pose, r.cov
            n += t.shape[0]
            if bar is not None:
                bar.update(int(t.shape[0] * 24))
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    print(f"wrote {n} poses to {args.output}")
    return 0


def _cmd_ros_odometry(args: argparse.Namespace) -> int:
    from odokit.dead_reckoning import dead_reckon
    from odokit.io.robot_file import read_robot
    from odokit.io.rosbag import read_joint_states, write_odometry

    rf = read_robot(args.robot)
    robot, noise = rf.robot, rf.noise
    out = Path(args.output)
    if out.exists() and not args.force:
        raise CliError(f"{out} exists; pass --force to overwrite it")
    log = read_joint_states(args.input, args.left_joint, args.right_joint, args.topic)
    dl = np.diff(log.left) * robot.left_diameter / 2
    dr = np.diff(log.right) * robot.right_diameter / 2
    r = dead_reckon(dl, dr, robot.wheel_base, noise.k_left, noise.k_right)
    dt = np.diff(log.t)
    if np.any(dt <= 0):
        raise CliError(f"{args.input}: JointState stamps must increase strictly")
    from odokit.online import twist

    twists = np.full((log.t.size, 2), np.nan)
    tc = np.zeros((log.t.size, 2, 2))
    twists[1:], tc[1:] = twist(
        dl, dr, dt, robot.wheel_base, noise.k_left**2 * np.abs(dl), noise.k_right**2 * np.abs(dr)
    )
    write_odometry(
        out,
        log.t,
        r.poses,
        r.covs,
        topic=args.odom_topic,
        force=args.force,
        twists=twists,
        twist_covs=tc,
    )
    print(f"wrote {log.t.shape[0]} nav_msgs/Odometry messages to {out}")
    return 0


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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
