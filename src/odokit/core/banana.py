"""A confidence region that follows the banana (Long, Wolfe, Mashner, Chirikjian, RSS 2012).

The end pose is summarised as ``g = g_bar exp(xi^)`` with ``xi = (v_1, v_2, omega)`` Gaussian
in SE(2) exponential coordinates, ``xi ~ N(0, S)``, around the noise-free end pose
``g_bar``. The exponential map bends a Gaussian in ``xi`` into the banana the position
scatter shows: the position is ``p_bar + R(theta_bar) V(omega) v`` with
``V(w) = [[sin w / w, -(1 - cos w) / w], [(1 - cos w) / w, sin w / w]]``.

``S`` comes either from first-order propagation (the first-order covariance in the end's
body frame, which is what first-order propagation in exponential coordinates gives) or,
``method="exact"``, by matching the distribution's Cartesian covariance to the exact
moments of :mod:`odokit.core.exact` (six equations for the six entries of ``S``,
solved from the first-order start; the map from ``S`` to Cartesian moments is a 1-D
Gauss-Hermite quadrature over ``omega``, since ``v`` given ``omega`` is Gaussian).

The 95 % region in the plane is the highest-density region of the position's marginal
density ``f(p) = int N((V(w)^-1 R^T (p - p_bar), w); 0, S) / |det V(w)| dw``: the set
``f >= t`` whose probability is 0.95, with ``t`` the 5 % quantile of ``f`` over seeded
draws of the distribution itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from odokit.core._noise_args import RobotNoise, wheel_only
from odokit.core.checks import FloatArray, as_cov, as_pose, as_wheel_log
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.exact import exact_moments
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["Banana", "fit_banana"]

_GX, _GW = np.polynomial.hermite_e.hermegauss(60)
_GW = _GW / np.sqrt(2 * np.pi)
_MIN_HEADING_VAR = 1e-100  # the fit squares variances: 1e-200 is still a normal float


def _v(w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``sin w / w`` and ``(1 - cos w) / w`` without cancellation."""
    h = 0.5 * w
    with np.errstate(invalid="ignore", divide="ignore"):
        sh = np.where(h == 0, 1.0, np.sin(h) / np.where(h == 0, 1.0, h))
    return sh * np.cos(h), sh * np.sin(h)


def _rot(t: float) -> FloatArray:
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


@dataclass(frozen=True)
class Banana:
    """``g_bar exp(xi)``, ``xi ~ N(0, cov_xi)``; ``pose`` is ``g_bar`` as ``[x, y, theta]``."""

    pose: FloatArray
    cov_xi: FloatArray
    seed: int = 0
    _t95: list[float] = field(default_factory=list, repr=False, compare=False)

    def sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """``n`` poses drawn from the distribution, shape (n, 3)."""
        xi = rng.multivariate_normal(np.zeros(3), self.cov_xi, n)
        s, c = _v(xi[:, 2])
        v = np.column_stack((s * xi[:, 0] - c * xi[:, 1], c * xi[:, 0] + s * xi[:, 1]))
        p = self.pose[:2] + v @ _rot(self.pose[2]).T
        return np.column_stack((p, self.pose[2] + xi[:, 2]))

    def position_density(self, points: ArrayLike, nodes: int = 400) -> FloatArray:
        """Marginal density of the position at ``points`` (n, 2), 1/m^2."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        q = (p - self.pose[:2]) @ _rot(self.pose[2])  # body frame of g_bar
        sw = float(np.sqrt(self.cov_xi[2, 2]))
        ws = np.linspace(-8 * sw, 8 * sw, nodes)
        inv = np.linalg.inv(self.cov_xi)
        norm = 1.0 / np.sqrt((2 * np.pi) ** 3 * np.linalg.det(self.cov_xi))
        out = np.zeros(p.shape[0])
        (a00, a01, a02), (_, a11, a12), (_, _, a22) = 0.5 * (inv + inv.T)
        q0, q1 = q[:, 0], q[:, 1]
        for w in ws:
            s, c = _v(np.array(w))
            det = float(s * s + c * c)
            # V^-1 = [[s, c], [-c, s]] / det; xi = (V^-1 q, w), its quadratic form expanded
            v0, v1 = (s * q0 + c * q1) / det, (s * q1 - c * q0) / det
            form = v0 * (a00 * v0 + 2 * (a01 * v1 + a02 * w)) + v1 * (a11 * v1 + 2 * a12 * w)
            out += np.exp(-0.5 * (form + a22 * w * w)) * (norm / det)
        out *= ws[1] - ws[0]
        return out

    def level_95(self, draws: int = 20_000) -> float:
        """The density level of the 95 % highest-density region (seeded draws)."""
        if not self._t95:
            pts = self.sample(draws, np.random.default_rng(self.seed))
            self._t95.append(float(np.quantile(self.position_density(pts[:, :2]), 0.05)))
        return self._t95[0]

    def contains_95(self, points: ArrayLike) -> np.ndarray:
        """Whether each position lies in the 95 % region."""
        return self.position_density(points) >= self.level_95()

    def cartesian_moments(self) -> tuple[FloatArray, FloatArray]:
        """Mean (3,) and covariance (3, 3) of the pose under this distribution."""
        s_ = self.cov_xi
        sw = float(np.sqrt(s_[2, 2]))
        w = _GX * sw
        a = s_[:2, 2] / s_[2, 2]
        sc = s_[:2, :2] - np.outer(s_[:2, 2], s_[:2, 2]) / s_[2, 2]
        s, c = _v(w)
        vm = np.stack([np.stack([s, -c], -1), np.stack([c, s], -1)], -2)
        mu = a[None, :] * w[:, None]
        ev = np.einsum("nij,nj->ni", vm, mu)
        m1 = _GW @ ev
        second = np.einsum("nij,njk,nlk->nil", vm, sc[None] + np.einsum("ni,nj->nij", mu, mu), vm)
        m2 = np.einsum("n,nij->ij", _GW, second)
        mw = _GW @ (ev * w[:, None])
        r = _rot(self.pose[2])
        mean = np.append(self.pose[:2] + r @ m1, self.pose[2])
        cov = np.zeros((3, 3))
        cov[:2, :2] = r @ (m2 - np.outer(m1, m1)) @ r.T
        cov[:2, 2] = cov[2, :2] = r @ mw
        cov[2, 2] = s_[2, 2]
        return mean, 0.5 * (cov + cov.T)


def fit_banana(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: RobotNoise = None,
    method: str = "exact",
    seed: int = 0,
) -> Banana:
    """The exponential-coordinate Gaussian of the end pose (module docstring).

    ``method``: "first-order" or "exact" (matched to the exact moments). The model is
    eq. 4's: a nonzero SlipNoise in ``noise`` is refused (``OdokitInputError``).
    """
    if method not in ("first-order", "exact"):
        raise OdokitInputError(f"Expected `method` 'first-order' or 'exact', got {method!r}")
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = wheel_only(wheel_base, k_left, k_right, noise, "fit_banana")
    p0, c0 = as_pose(pose0, "pose0"), as_cov(cov0, "cov0")
    fo = dead_reckon(dl, dr, b, kl, kr, pose0=p0, cov0=c0, engine="numpy")
    if not fo.cov[2, 2] >= _MIN_HEADING_VAR:
        raise OdokitInputError(
            f"Expected `k_left`, `k_right`, `d_left` and `d_right` to give a heading variance "
            f"> 0 for the banana (at least {_MIN_HEADING_VAR:g} rad^2: its products of "
            f"variances underflow below), got {fo.cov[2, 2]:.3g}"
        )
    rb = np.eye(3)
    rb[:2, :2] = _rot(fo.pose[2]).T
    s0 = rb @ fo.cov @ rb.T
    s0 = 0.5 * (s0 + s0.T)
    if method == "first-order":
        return Banana(fo.pose, s0, seed)
    target = exact_moments(dl, dr, b, kl, kr, pose0=p0, cov0=c0).cov
    d = np.diag(target)
    sc = np.sqrt(np.maximum(d, 1e-24 * d.max()))  # a zero variance must not divide
    iu = np.tril_indices(3)
    # the start: a Cholesky factor of s0, which may be singular (one noiseless wheel that
    # does not move); lifted by 1e-12 of its size, far below what the fit resolves
    l0 = np.linalg.cholesky(s0 + 1e-12 * np.trace(s0) * np.eye(3))

    def resid(x: FloatArray) -> FloatArray:
        lo = np.zeros((3, 3))
        lo[iu] = x
        _, c = Banana(fo.pose, lo @ lo.T).cartesian_moments()
        out: FloatArray = ((c - target) / np.outer(sc, sc))[iu]
        return out

    sol = least_squares(resid, l0[iu], xtol=1e-14, ftol=1e-14)
    lo = np.zeros((3, 3))
    lo[iu] = sol.x
    return Banana(fo.pose, lo @ lo.T, seed)
