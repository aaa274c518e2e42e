"""Figures (optional extra ``plot``: matplotlib). Each function draws on axes it is given.

The 95 % ellipse of a 2-D Gaussian is the contour ``e^T C^-1 e = chi2_2(0.95)`` with the
chi-square quantile ``-2 ln 0.05 = 5.991`` (2 dof); its semi-axes are
``sqrt(5.991 lambda_i)`` (GTSAM's 2.4477 is ``sqrt(5.991)``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from odokit.errors import OdokitInputError

__all__ = ["ellipse_points", "plot_endpoint_errors"]

CHI2_2DOF_95 = -2.0 * math.log(0.05)


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise OdokitInputError("plotting needs matplotlib: pip install 'odokit[plot]'") from exc
    return plt


def ellipse_points(mean: ArrayLike, cov: ArrayLike, n: int = 200) -> np.ndarray:
    """Points (n, 2) on the 95 % ellipse of a 2-D Gaussian."""
    m = np.asarray(mean, dtype=float)[:2]
    c = np.asarray(cov, dtype=float)[:2, :2]
    lam, vec = np.linalg.eigh(c)
    t = np.linspace(0, 2 * np.pi, n)
    circle = np.stack((np.cos(t), np.sin(t)), axis=-1)
    out: np.ndarray = m + (circle * np.sqrt(CHI2_2DOF_95 * np.clip(lam, 0, None))) @ vec.T
    return out


def plot_endpoint_errors(
    ax: Any,
    errors: ArrayLike,
    model_cov: ArrayLike,
    *,
    dims: tuple[int, int] = (0, 1),
    labels: tuple[str, str] = ("e_x (mm)", "e_y (mm)"),
    scale: tuple[float, float] = (1e3, 1e3),
) -> None:
    """Chong & Kleeman Fig. 4: end-point errors, their sample 95 % ellipse and the model's.

    ``errors`` (n, 3); ``model_cov`` (3, 3), centred on the errors' mean.
    """
    e = np.asarray(errors, dtype=float)
    c = np.asarray(model_cov, dtype=float)
    i, j = dims
    sc = np.array(scale)
    pts = e[:, [i, j]] * sc
    mean = pts.mean(axis=0)
    sample = np.cov(pts, rowvar=False)
    model = c[np.ix_([i, j], [i, j])] * np.outer(sc, sc)
    ax.plot(pts[:, 0], pts[:, 1], "k.", label="runs")
    for cov, style, name in ((sample, "b--", "95 % of the data"), (model, "r-", "95 % model")):
        q = ellipse_points(mean, cov)
        ax.plot(q[:, 0], q[:, 1], style, label=name)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(loc="best", fontsize="small")
