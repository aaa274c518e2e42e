"""The covariance-over-time figure: standard deviations in three panels, in mm and deg."""

from __future__ import annotations

import io

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from odokit import dead_reckon
from odokit.errors import OdokitInputError
from odokit.plot import plot_covariance_elements, pyplot, save_figure


def _log() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    dl = rng.uniform(0.0, 0.02, 300)
    r = dead_reckon(dl, dl + 0.003, 0.2, 0.002, 0.003)
    return np.arange(301) * 0.05, r.covs


def test_one_axes_is_split_into_three_panels_with_units() -> None:
    plt = pyplot()
    t, covs = _log()
    fig, ax = plt.subplots(1, 2)
    axes = plot_covariance_elements(ax[1], t, covs)
    assert len(fig.axes) == 4 and ax[1] not in fig.axes
    assert [a.get_ylabel() for a in axes] == ["sigma x (mm)", "sigma y (mm)", "sigma theta (deg)"]
    std = np.sqrt(np.diagonal(covs, axis1=1, axis2=2))
    for a, want in zip(
        axes, (std[:, 0] * 1e3, std[:, 1] * 1e3, np.degrees(std[:, 2])), strict=True
    ):
        np.testing.assert_allclose(a.get_lines()[0].get_xydata(), np.c_[t, want], rtol=1e-12)
    corr = covs[-1, 0, 1] / (std[-1, 0] * std[-1, 1])
    assert f"corr x-y {corr:+.2f}" in axes[0].get_legend().get_texts()[0].get_text()
    buf = io.BytesIO()
    save_figure(fig, buf, dpi=150)  # tight_layout without a warning (warnings are errors)
    plt.close(fig)
    assert buf.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"


def test_three_axes_are_drawn_on() -> None:
    plt = pyplot()
    t, covs = _log()
    fig, axes = plt.subplots(3, 1, sharex=True)
    got = plot_covariance_elements(axes, t, covs)
    assert got == list(axes)
    plt.close(fig)


def test_bad_input() -> None:
    plt = pyplot()
    t, covs = _log()
    fig, axes = plt.subplots(2, 1)
    with pytest.raises(OdokitInputError, match="one axes or three, got 2"):
        plot_covariance_elements(axes, t, covs)
    with pytest.raises(
        OdokitInputError, match=r"shape \(N, 3, 3\), got \(301,\) and \(300, 3, 3\)"
    ):
        plot_covariance_elements(axes[0], t, covs[1:])
    plt.close(fig)
