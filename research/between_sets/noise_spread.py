"""Why the noise terms get no between-set term: what a spread of them between sets does.

    python research/between_sets/noise_spread.py

The predicted covariance is linear in the error model's variances (eq. 4 and the slip
terms: each term adds its variance times a unit response), so over sets whose variances
differ it averages to the covariance at the mean variances, which the pooled fit
estimates: the mean NEES stays 3. What the spread changes is the shape: the end errors of
a set whose variances are ``s`` times the mean are Gaussian with ``s P``, the pooled ones a
scale mixture. Printed: the share of end errors inside the 95 % region of ``P`` (chi-square,
3 degrees of freedom) when ``s`` is lognormal with mean 1 and coefficient of variation
``cv`` between sets (every variance of a set scaled alike, the case that moves the share
most for a given spread), by quadrature; and the mean NEES, ``3 E[s] = 3``.
"""

from __future__ import annotations

import math

from scipy import integrate, stats

from odokit.core.stats import CHI2_3DOF_95


def share_inside(cv: float) -> float:
    """P(chi2_3 * s <= CHI2_3DOF_95) for s lognormal, mean 1, coefficient of variation cv."""
    if cv == 0.0:
        return float(stats.chi2.cdf(CHI2_3DOF_95, 3))
    sigma = math.sqrt(math.log1p(cv * cv))
    s = stats.lognorm(sigma, scale=math.exp(-0.5 * sigma * sigma))
    value, _ = integrate.quad(
        lambda x: stats.chi2.cdf(CHI2_3DOF_95 / x, 3) * s.pdf(x), 0.0, math.inf, limit=200
    )
    return float(value)


def main() -> None:
    print("noise variances spread between sets (lognormal, mean 1): the share inside the")
    print("95 % region of the mean-variance covariance; the mean NEES stays 3")
    print(f"{'cv':>5}  {'inside 95 %':>11}")
    for cv in (0.0, 0.2, 0.3, 0.5, 0.7, 1.0):
        print(f"{cv:5.1f}  {100 * share_inside(cv):9.2f} %")


if __name__ == "__main__":
    main()
