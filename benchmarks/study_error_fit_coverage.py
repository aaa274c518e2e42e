"""Study: synthetic coverage of the error-model fit's 95 % profile intervals, at scale.

The larger version of ``tests/calibration/test_error_fit_coverage.py`` (same paths and
fixed model; its module docstring describes the data sets), at the test's noise (end
heading sd 0.06-0.12 rad) and at 1.43 times that (0.09-0.17 rad, where the first-order
model starts to fail).
Prints, per parameter, the truth, the mean and sd of the estimates, the mean's bias in
standard errors of the mean for the standard deviation (``z(sd)``) and for the variance
(``z(var)``), and the interval coverage with its binomial standard error.

    python benchmarks/study_error_fit_coverage.py [--sets 200] [--reps 6] [--seed 7] [--every S]

``--every S`` fits windows of S seconds along the whole motion instead of the end points
(``fit_error_model(every=S)``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--reps", type=int, default=6, help="runs per path and data set")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--every", type=float, default=None, help="windows of S seconds")
    args = ap.parse_args()
    for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(v, "1")  # before numpy loads: BLAS threads only cost here
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    study = importlib.import_module("test_error_fit_coverage")
    for label, truth in (("test noise", study.COVERAGE_TRUTH), ("1.43 x noise", study.TRUTH)):
        t0 = time.perf_counter()
        rows = study.coverage_study(
            args.sets, args.reps, seed=args.seed, truth=truth, every=args.every
        )
        what = "end points" if args.every is None else f"windows of {args.every} s"
        print(f"\n{label}, {what}: {args.sets} synthetic data sets of {4 * args.reps} runs,")
        print(f"truth {truth}")
        print(study.table(rows))
        print(f"({time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
