"""Argument types, shared options and printing for the odokit command."""

from __future__ import annotations

import argparse
import json
import math
from typing import NoReturn

import numpy as np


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


def _num(v: object) -> float:
    if not isinstance(v, int | float):  # pragma: no cover - internal results are numbers
        raise CliError(f"expected a number, got {v!r}")
    return float(v)


def _cov0(args: argparse.Namespace) -> np.ndarray | None:
    if args.cov0_diag is not None:
        return np.diag(args.cov0_diag)
    if args.cov0 is not None:
        return np.array(args.cov0).reshape(3, 3)
    return None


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
    from odokit.core.kelly import EncoderNoise, ErrorModel, GyroNoise, WheelNoise

    sources: list[object] = []
    if args.k_left or args.k_right:
        sources.append(WheelNoise(args.k_left, args.k_right))
    if args.encoder_alpha:
        sources.append(EncoderNoise(args.encoder_alpha))
    if args.gyro_density:
        sources.append(GyroNoise(args.gyro_density))
    return ErrorModel(tuple(sources))  # type: ignore[arg-type]


def _trajectory(args: argparse.Namespace) -> object:
    from odokit.core.kelly import Trajectory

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


def _print_prediction(args: argparse.Namespace, pose: np.ndarray, cov: np.ndarray) -> None:
    if args.json:
        print(json.dumps({"pose": pose.tolist(), "cov": cov.tolist(), "model": args.model}))
    else:
        print(_summary(pose, cov, args.model))
