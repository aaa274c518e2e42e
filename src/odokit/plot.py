"""Figures (optional extra ``plot``: matplotlib). Each function draws on axes it is given.

The 95 % ellipse of a 2-D Gaussian is the contour ``e^T C^-1 e = chi2_2(0.95)`` with the
chi-square quantile ``-2 ln 0.05 = 5.991`` (2 dof); its semi-axes are
``sqrt(5.991 lambda_i)`` (GTSAM's 2.4477 is ``sqrt(5.991)``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.stats import CHI2_2DOF_95
from odokit.errors import OdokitInputError

__all__ = [
    "ellipse_points",
    "plot_covariance_elements",
    "plot_endpoint_errors",
    "plot_held_out",
    "plot_path_ellipses",
    "plot_simulated_endpoints",
    "plot_trajectories",
    "plot_umbmark",
    "save_figure",
]


def pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise OdokitInputError("plotting needs matplotlib: pip install 'odokit[plot]'") from exc
    return plt


FIGURE_DPI = 150  # every figure odokit writes
# written into every figure's metadata, by which --force knows an earlier figure of odokit's
# (odokit.io.outputs.FIGURE_MARK, which a test holds equal: plot imports nothing of io)
FIGURE_MARK = "odokit"


def save_figure(fig: Any, file: Any, *, format: str = "png", dpi: float = FIGURE_DPI) -> None:
    """Lay out ``fig`` and save it to ``file`` (a path or a binary file object, e.g. of
    :func:`odokit.io.outputs.atomic_file`) in ``format`` (``png``, ``pdf``, ``svg``, ...).
    The figure is not closed: the caller owns it."""
    fig.tight_layout()
    key = {"png": "Software", "pdf": "Creator", "svg": "Creator", "eps": "Creator", "ps": "Creator"}
    meta = {key[format]: FIGURE_MARK} if format in key else None  # what --force recognises
    fig.savefig(file, format=format, dpi=dpi, metadata=meta)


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


def plot_path_ellipses(
    ax: Any,
    poses: ArrayLike,
    covs: ArrayLike,
    *,
    every: int = 50,
    truth: ArrayLike | None = None,
    label: str = "odometry",
) -> None:
    """A path with the 95 % position ellipse every ``every`` samples (and the truth)."""
    p = np.asarray(poses, dtype=float)
    c = np.asarray(covs, dtype=float)
    if truth is not None:
        g = np.asarray(truth, dtype=float)
        ax.plot(g[:, 0], g[:, 1], "k-", lw=1, label="ground truth")
    ax.plot(p[:, 0], p[:, 1], "b-", lw=1, label=label)
    for k in range(every, p.shape[0], every):
        q = ellipse_points(p[k], c[k], n=80)
        ax.plot(q[:, 0], q[:, 1], "r-", lw=0.7)
    ax.plot([], [], "r-", lw=0.7, label="95 % ellipses")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.axis("equal")
    ax.legend(loc="best", fontsize="small")


def _three_axes(ax: Any) -> list[Any]:
    """Three stacked axes: ``ax`` if it is a sequence of three, else ``ax``'s place split."""
    if isinstance(ax, (list, tuple, np.ndarray)):
        axes = list(np.ravel(np.asarray(ax, dtype=object)))
        if len(axes) != 3:
            raise OdokitInputError(f"Expected one axes or three, got {len(axes)}")
        return axes
    fig, spec = ax.figure, ax.get_subplotspec()
    if spec is None:
        raise OdokitInputError("Expected `ax` to be a subplot (or give three axes)")
    ax.remove()
    sub = spec.subgridspec(3, 1, hspace=0.08)
    first = fig.add_subplot(sub[0])
    return [first, fig.add_subplot(sub[1], sharex=first), fig.add_subplot(sub[2], sharex=first)]


def plot_covariance_elements(ax: Any, t: ArrayLike, covs: ArrayLike) -> list[Any]:
    """Standard deviations of x, y (mm) and theta (deg) over time, one panel each.

    Parameters
    ----------
    ax : matplotlib Axes, or a sequence of three
        Three axes (x, y, theta) to draw on; a single subplot is split into three stacked
        panels in its place (it is removed from its figure).
    t : array_like, shape (N,)
        Times, s.
    covs : array_like, shape (N, 3, 3)
        Pose covariances (world frame).

    Returns
    -------
    list of Axes
        The three panels drawn on. The square roots of the diagonal are shown; the
        correlations, which a plot of raw elements hides in mixed units, are in each
        panel's legend at the last sample.
    """
    tt = np.asarray(t, dtype=float)
    c = np.asarray(covs, dtype=float)
    if c.ndim != 3 or c.shape[1:] != (3, 3) or tt.shape != c.shape[:1]:
        raise OdokitInputError(
            f"Expected `t` shape (N,) and `covs` shape (N, 3, 3), got {tt.shape} and {c.shape}"
        )
    std = np.sqrt(np.clip(np.diagonal(c, axis1=1, axis2=2), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = c[-1] / np.outer(std[-1], std[-1])
    panels = [
        ("sigma x (mm)", std[:, 0] * 1e3, f"corr x-y {corr[0, 1]:+.2f}, x-theta {corr[0, 2]:+.2f}"),
        ("sigma y (mm)", std[:, 1] * 1e3, f"corr y-theta {corr[1, 2]:+.2f}"),
        ("sigma theta (deg)", np.degrees(std[:, 2]), None),
    ]
    axes = _three_axes(ax)
    for a, (label, y, note) in zip(axes, panels, strict=True):
        a.plot(tt, y, lw=1.0, label=note)
        a.set_ylabel(label)
        a.grid(True, lw=0.3)
        if note is not None:
            a.legend(loc="upper left", fontsize="small", title="at the end", title_fontsize="small")
    for a in axes[:-1]:
        a.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t (s)")
    return axes


def plot_umbmark(ax: Any, before: Mapping[str, ArrayLike], after: Mapping[str, ArrayLike]) -> None:
    """Chong & Kleeman Fig. 3: UMBmark end points and centres of gravity, before and after.

    ``before``/``after``: ``{"cw": errors (n, 2+), "ccw": errors (n, 2+)}`` in m.
    """
    styles = {"cw": "o", "ccw": "s"}
    for tag, data, color in (("before", before, "r"), ("after", after, "g")):
        for sense, e in data.items():
            e = np.asarray(e, dtype=float) * 1e3
            ax.plot(
                e[:, 0], e[:, 1], styles[sense], color=color, mfc="none", label=f"{sense} {tag}"
            )
            cg = e[:, :2].mean(axis=0)
            ax.plot(cg[0], cg[1], "x", color=color, ms=12, mew=2)
    ax.axhline(0, color="0.8", lw=0.5)
    ax.axvline(0, color="0.8", lw=0.5)
    ax.set_xlabel("e_x (mm)")
    ax.set_ylabel("e_y (mm)")
    ax.set_title("UMBmark end points (x: centres of gravity)")
    ax.legend(loc="best", fontsize="small")


def plot_simulated_endpoints(ax: Any, samples: ArrayLike, mean: ArrayLike, cov: ArrayLike) -> None:
    """Chong & Kleeman Fig. 4 style for a simulation: end points against the predicted
    95 % ellipse."""
    s = np.asarray(samples, dtype=float)
    ax.plot(s[:, 0], s[:, 1], ".", color="0.5", ms=2, label="simulated end points")
    q = ellipse_points(mean, cov)
    ax.plot(q[:, 0], q[:, 1], "r-", label="95 % predicted")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.axis("equal")
    ax.legend(loc="best", fontsize="small")


def plot_trajectories(
    ax: Any, truth: ArrayLike, paths: Mapping[str, ArrayLike], *, title: str | None = None
) -> None:
    """Ground truth against dead-reckoned paths (e.g. nominal and calibrated), in m."""
    plot_held_out(ax, [(truth, paths)], title=title)


def plot_held_out(
    ax: Any,
    runs: Sequence[tuple[ArrayLike, Mapping[str, ArrayLike]]],
    *,
    title: str | None = None,
) -> None:
    """Runs ``(truth, {name: path})`` (poses in m), each ground truth against its
    dead-reckoned paths: one colour per name, one legend entry per name, equal axes."""
    colors: dict[str, str] = {}
    for i, (truth, paths) in enumerate(runs):
        g = np.asarray(truth, dtype=float)
        ax.plot(g[:, 0], g[:, 1], "k-", lw=1.5, label="ground truth" if i == 0 else None)
        for name, p in paths.items():
            q = np.asarray(p, dtype=float)
            c = colors.setdefault(name, f"C{len(colors)}")
            ax.plot(q[:, 0], q[:, 1], color=c, lw=1, label=name if i == 0 else None)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.axis("equal")
    if title is not None:
        ax.set_title(title)
    ax.legend(loc="best", fontsize="small")


def plot_end_errors_with_regions(
    ax: Any,
    errors: ArrayLike,
    covs: ArrayLike,
    *,
    inside: Sequence[bool] | None = None,
    title: str | None = None,
) -> None:
    """End position errors (mm) of runs, each with its own predicted 95 % region.

    ``errors`` (N, >=2) and ``covs`` (N, >=2, >=2) in m; every run's ellipse is centred on
    the origin (where its error is predicted to be), drawn in the colour of its point; a
    point outside its own ellipse is an error the covariance did not expect. The 95 %
    ellipse of a 2-D marginal is at ``chi2_2(0.95)`` (:func:`ellipse_points`). ``inside``
    (one flag per run, e.g. the 3-dof verdict that includes the heading) colours the runs
    instead of the 2-D test: red for a run outside.
    """
    e = np.asarray(errors, dtype=float)[:, :2] * 1e3
    c = np.asarray(covs, dtype=float)[:, :2, :2] * 1e6
    for i in range(e.shape[0]):
        ok = float(e[i] @ np.linalg.solve(c[i], e[i])) <= CHI2_2DOF_95
        color = "C0" if (ok if inside is None else inside[i]) else "C3"
        pts = ellipse_points(np.zeros(2), c[i])
        ax.plot(pts[:, 0], pts[:, 1], color=color, lw=0.6, alpha=0.5)
        ax.plot(e[i, 0], e[i, 1], "o", color=color, ms=3)
    ax.axhline(0.0, color="0.8", lw=0.5)
    ax.axvline(0.0, color="0.8", lw=0.5)
    ax.set_xlabel("end error x (mm)")
    ax.set_ylabel("end error y (mm)")
    ax.axis("equal")
    if title is not None:
        ax.set_title(title, fontsize="small")
