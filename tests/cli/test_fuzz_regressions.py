"""Causes the CLI fuzz (``tests/cli/test_fuzz_cli.py``) found in the core numerics, each kept
as a regression case: the command must exit 2 with exactly one ``odokit: error:`` line,
no traceback and no warning (``fuzz_contract.check``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzz_contract import check

# Causes this fuzz found in the core numerics, each kept as a regression case: it must
# exit 2 with one error line.


def _fixed(argv: str, ident: str) -> object:
    return pytest.param(argv.split(), id=ident)


KNOWN = [
    # systematic-error propagation and Trajectory.from_wheels: a tiny wheel base makes the
    # turn (d_right - d_left) / B beyond the heading bound (odokit.core.trajectory) or
    # overflows the sensitivities; huge moves overflow them
    _fixed(
        "systematic --move 0,0 --move 0,1 --wheel-base 5.63610523657808e-168",
        "systematic-tiny-wheel-base",
    ),
    _fixed("systematic --move 1,1 --wheel-base 1e-320", "systematic-subnormal-wheel-base"),
    _fixed(
        "systematic --move 1e300,1e300 --wheel-base 0.4 --left-scale-error 0.1",
        "systematic-huge-move",
    ),
    _fixed(
        "systematic --move 1,1.1 --wheel-base 0.4 --left-scale-error 1e308",
        "systematic-huge-parameter-error",
    ),
    # sizing: the wheel noise's densities over a subnormal wheel base overflow; a bound
    # whose square overflows (a Python float power raised OverflowError)
    _fixed(
        "requirement --move 1,1 --wheel-base 1e-320 --k-left 0.01 --max-std-x 0.1",
        "requirement-subnormal-wheel-base",
    ),
    _fixed(
        "requirement --move 1,1 --wheel-base 0.4 --k-left 0.01 --max-std-x 1e200",
        "requirement-huge-bound",
    ),
    _fixed(
        "requirement --move 1,1 --wheel-base 0.4 --k-left 1e-160 --max-ellipse-95 1e150",
        "requirement-ellipse-scale-overflows",
    ),
    # Kelly engine: extreme source densities, durations or wheel noise overflow
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --gyro-density 1e300 "
        "--speed 1e-300 --json",
        "kelly-overflow",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 1e-300 --model kelly --k-left 1e300",
        "kelly-huge-wheel-noise",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --gyro-density 1 --speed 1e-320",
        "kelly-subnormal-speed",
    ),
    # a finite heading beyond 2**32 rad: sin and cos of it carry no information
    _fixed(
        "predict --move 1e200,-1e200 --wheel-base 0.4 --model kelly",
        "kelly-meaningless-heading",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --pose0 0,0,1e20",
        "kelly-meaningless-initial-heading",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --cov0 1e308,0,0,0,1e308,0,0,0,1e308 --json",
        "first-order-huge-cov0",
    ),
    _fixed("predict --move 1e200,-1e200 --wheel-base 0.4", "first-order-meaningless-heading"),
]


@pytest.mark.parametrize("argv", KNOWN)
def test_known_causes_elsewhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    check(capsys, tmp_path, argv, statuses=(2,))
