"""When is first order enough? Coverage of three 95 % regions over simulated end points.

On Chong & Kleeman's Table 7 path (L = 15 m, R = 10 m, B = 0.4 m) with k_L = k_R = k, for
each k: 20,000 simulated runs (seeded), and the share of their end positions inside

* the first-order Cartesian 95 % ellipse (Chong & Kleeman's covariance, noise-free mean),
* the exact-moment Cartesian 95 % ellipse (odokit.core.exact),
* the 95 % banana region (odokit.core.banana, matched to the exact moments).

Prints the table of docs/first_order.md and draws docs/figures/banana.png.

    python examples/banana_regions.py [OUT.png]
"""

from __future__ import annotations

import sys

import numpy as np

from odokit import dead_reckon
from odokit.core.banana import fit_banana
from odokit.core.exact import exact_moments
from odokit.core.montecarlo import simulate

CHI2_2_95 = -2.0 * np.log(0.05)


def inside_ellipse(points: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    e = points - mean[:2]
    out: np.ndarray = np.einsum("ni,ij,nj->n", e, np.linalg.inv(cov[:2, :2]), e) <= CHI2_2_95
    return out


def main(out: str | None = None) -> None:
    moves = ([15.0], [10.0])
    print("| k (m^1/2) | heading std (rad) | first-order ellipse | exact-moment ellipse | banana |")
    print("|---|---|---|---|---|")
    keep = None
    for k in (0.01, 0.02, 0.03, 0.05, 0.1, 0.5):
        parts = 4000 if k >= 0.5 else 400
        sim = simulate(*moves, 0.4, k, k, runs=20_000, partitions=parts, seed=7)
        p = sim.samples[:, :2]
        fo = dead_reckon(*moves, 0.4, k, k)
        ex = exact_moments(*moves, 0.4, k, k)
        ban = fit_banana(*moves, 0.4, k, k)
        row = (
            np.mean(inside_ellipse(p, fo.pose, fo.cov)),
            np.mean(inside_ellipse(p, ex.pose, ex.cov)),
            np.mean(ban.contains_95(p)),
        )
        print(f"| {k} | {np.sqrt(fo.cov[2, 2]):.3f} | {row[0]:.1%} | {row[1]:.1%} | {row[2]:.1%} |")
        if k == 0.05:
            keep = (sim, fo, ex, ban)
    if out and keep is not None:
        from odokit.plot import ellipse_points, pyplot

        sim, fo, ex, ban = keep
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(7, 6))
        s = sim.samples[:4000]
        ax.plot(s[:, 0], s[:, 1], ".", color="0.6", ms=2, label="simulated end points")
        for mean, cov, style, name in (
            (fo.pose, fo.cov, "b--", "first-order ellipse"),
            (ex.pose, ex.cov, "g-", "exact-moment ellipse"),
        ):
            q = ellipse_points(mean, cov)
            ax.plot(q[:, 0], q[:, 1], style, label=name)
        xs = np.linspace(s[:, 0].min() - 0.5, s[:, 0].max() + 0.5, 160)
        ys = np.linspace(s[:, 1].min() - 0.5, s[:, 1].max() + 0.5, 160)
        gx, gy = np.meshgrid(xs, ys)
        f = ban.position_density(np.column_stack((gx.ravel(), gy.ravel()))).reshape(gx.shape)
        ax.contour(gx, gy, f, levels=[ban.level_95()], colors="r")
        ax.plot([], [], "r-", label="banana 95 % region")
        ax.set_title("Table 7 path, k = 0.05 m^1/2: 95 % regions")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.axis("equal")
        ax.legend(loc="best", fontsize="small")
        fig.tight_layout()
        fig.savefig(out, dpi=100)
        print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
