"""Derive the arc moments of odokit.core._moments with sympy and check the table.

Run by hand when changing the moments (needs sympy, not a runtime dependency):

    python tools/derive_moments.py

It integrates each product of ``1, c, s, X, Y`` over u in [0, 1] symbolically and checks
that it equals ``N(a) / a**m`` from the table NUMERATORS, exiting non-zero otherwise.
"""

from __future__ import annotations

import sys

import sympy as sp

from odokit.core._moments import NUMERATORS


def main() -> int:
    a, u = sp.symbols("a u", real=True, nonzero=True)
    f = {
        "c": sp.cos(a * u),
        "s": sp.sin(a * u),
        "X": (sp.sin(a) - sp.sin(a * u)) / a,
        "Y": (sp.cos(a * u) - sp.cos(a)) / a,
    }
    kinds = {"1": lambda k: 1, "sin": lambda k: sp.sin(k * a), "cos": lambda k: sp.cos(k * a)}
    bad = 0
    for name, (m, terms) in NUMERATORS.items():
        integrand = sp.Integer(1)
        for ch in name:
            integrand *= f[ch]
        exact = sp.integrate(sp.expand(sp.expand_trig(integrand)), (u, 0, 1))
        table = (
            sum(
                sp.Rational(c.numerator, c.denominator) * a**p * kinds[kd](k)
                for c, p, kd, k in terms
            )
            / a**m
        )
        ok = sp.simplify(sp.expand_trig(exact - table)) == 0
        bad += not ok
        print(f"{name:>3}: {'ok ' if ok else 'BAD'} {sp.simplify(exact)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
