"""Study: synthetic coverage of the generic drive calibration's 95 % intervals, per drive.

The larger version of the coverage tests in ``tests/calibration/test_drive_fit.py`` (its
``EXAMPLES``: the true drive, noise and fitted fields of every drive kind covered, and the
test-only drive with a lateral parameter). Each data set: 2 runs of 1000 samples at 20 Hz
on the drive's example path (:func:`odokit.calibration.drive_fit.coverage_study`). Prints,
per parameter and noise field, the truth, the estimates' mean and sd, and the share of
data sets whose interval covers the truth (binomial se ``sqrt(.95 * .05 / n)``).

A kind whose windows the fit refuses is reported with why, and the study goes on.

    python benchmarks/study_drive_fit_coverage.py [--sets 200] [--seed 1000] [--kind KIND]
        [--samples 1000]
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--kind", action="append", help="drive kinds (default every one covered)")
    ap.add_argument("--samples", type=int, default=1000, help="samples per run (20 Hz, 2 runs)")
    args = ap.parse_args()
    for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(v, "1")  # before numpy loads: BLAS threads only cost here
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "calibration"))
    tests = importlib.import_module("test_drive_fit")
    from odokit.calibration.drive_fit import coverage_study

    se = math.sqrt(0.95 * 0.05 / args.sets)
    for kind in args.kind or list(tests.EXAMPLES):
        drive, noise, fields = tests.EXAMPLES[kind]
        t0 = time.process_time()
        print(f"\n{kind}: {drive}\nnoise {noise}; fitted {fields or 'none (noise known)'}")
        try:
            study = coverage_study(
                drive, noise, sets=args.sets, seed=args.seed, fit=fields, samples=args.samples
            )
        except ValueError as exc:  # OdokitInputError: the fit refuses the kind's windows
            print(f"refused: {exc}")
            continue
        print(f"binomial se of a 95 % coverage {se:.3f}")
        print(study.table())
        print(f"({time.process_time() - t0:.0f} s CPU)", flush=True)


if __name__ == "__main__":
    main()
