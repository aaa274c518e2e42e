"""Figures: rendered to PNG, and what was drawn checked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from odokit.core.stats import CHI2_2DOF_95
from odokit.plot import ellipse_points, plot_endpoint_errors, pyplot


def test_ellipse_semi_axes_follow_the_chi_square_quantile() -> None:
    cov = np.array([[4.0, 0.0], [0.0, 1.0]])
    p = ellipse_points([1.0, -1.0], cov, n=401)
    r = np.linalg.norm(p - [1.0, -1.0], axis=1)
    assert r.max() == pytest.approx(np.sqrt(CHI2_2DOF_95 * 4.0), rel=1e-6)
    assert r.min() == pytest.approx(np.sqrt(CHI2_2DOF_95 * 1.0), rel=1e-4)


def test_fig4_panel(tmp_path: Path) -> None:
    plt = pyplot()
    rng = np.random.default_rng(0)
    errors = rng.normal(0, 0.01, size=(30, 3))
    fig, ax = plt.subplots()
    plot_endpoint_errors(ax, errors, np.eye(3) * 1e-4)
    lines = ax.get_lines()
    assert len(lines) == 3  # runs, data ellipse, model ellipse
    np.testing.assert_allclose(lines[0].get_xydata(), errors[:, :2] * 1e3)
    model = lines[2].get_xydata() - errors[:, :2].mean(axis=0) * 1e3
    assert np.linalg.norm(model, axis=1).max() == pytest.approx(
        np.sqrt(CHI2_2DOF_95 * 1e-4) * 1e3, rel=1e-6
    )
    out = tmp_path / "fig.png"
    fig.savefig(out)
    plt.close(fig)
    assert out.stat().st_size > 1000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
