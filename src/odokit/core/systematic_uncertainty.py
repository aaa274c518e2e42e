"""The calibration's own uncertainty in the pose covariance: uncertain systematic parameters.

A calibrated robot's systematic parameters ``p`` (wheel scales, wheel base; the conventions
of :mod:`odokit.core.systematic`) are not known exactly: the calibration fit has a
parameter covariance, and the parameters move between recording sets (day, floor, load,
tyre scrub at another mix of curvatures). Let ``delta = p_true - p_used`` be the parameter
error of the run at hand, ``delta ~ N(0, Sigma_p)``, one draw per run (fixed along it).
Derivations, numbered as the code that implements them:

1. To first order the pose error it causes after sample ``k`` is ``S_k delta`` with the
   sensitivity ``S_k = d pose_k / d p`` (shape 3 x n_p), Kelly's transition applied to the
   input errors each parameter causes (Kelly 2002, eq. 9 with a deterministic input)::

       S_k = Phi_k S_{k-1} + B_k,    S_0 = 0 (or a carried S),

   ``Phi_k = T(p_k - p_{k-1})`` (the transition of odokit.core.engine) and ``B_k`` the arc
   Jacobian times the sample's input error per unit parameter
   (:func:`odokit.core.systematic.sensitivities`).
2. ``delta`` is independent of the per-sample random errors, so the pose covariance is::

       P_k = P_random,k + S_k Sigma_p S_k^T.

   The systematic part is fully correlated along the path: it grows with the distance
   times the turn and does not average out; its sign flips with the direction of a turn.
3. Chunked or online propagation carries ``(pose, P_random, S)``, never ``P_k`` alone:
   continuing from a state at sample ``j``, ``S_k = T(p_k - p_j) S_j + S_local,k`` with
   ``S_local`` the sensitivities of samples ``j+1..k`` from zero (derivation 1 unrolled;
   ``T(a) T(b) = T(a + b)``), and ``P_random`` is continued as any covariance.
4. A filter with pose fixes ``z = x + v, v ~ N(0, R)`` treats ``delta`` as a *consider*
   parameter (Schmidt): ``Sigma_p`` is never updated, the cross-covariance
   ``C = Cov(x_err, delta) = S Sigma_p`` is. With ``P = P_random + S Sigma_p S^T`` and the
   gain ``K = P (P + R)^-1`` (the full ``P``: the parameter uncertainty is in the
   innovation), the Joseph update is exact for both parts::

       x+ = x + K (z - x)         (heading innovation wrapped)
       S+ = (I - K) S
       P_random+ = (I - K) P_random (I - K)^T + K R K^T,

   so ``P+ = P_random+ + S+ Sigma_p S+^T`` is ``(I - K) P (I - K)^T + K R K^T`` (expand:
   the cross terms cancel), and propagation after the fix continues by derivation 3.

Parameters may be any of ``left_scale``, ``right_scale`` (fractions) and ``wheel_base``
(m). ``Sigma_p`` is the sum of the calibration fit's parameter covariance and the
between-set covariance (:func:`odokit.calibration.between_sets.fit_between_sets`); the
class keeps the between-set part for reports and robot files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray, as_finite, is_psd
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = [
    "UNCERTAIN_PARAMETERS",
    "SystematicUncertainty",
    "consider_update",
    "continue_sensitivity",
    "pose_sensitivity",
    "systematic_covariance",
]

UNCERTAIN_PARAMETERS = ("left_scale", "right_scale", "wheel_base")
UNITS = {"left_scale": "1", "right_scale": "1", "wheel_base": "m"}
_PSD_RTOL = 1e-10


def _as_names(names: object, what: str = "names") -> tuple[str, ...]:
    if isinstance(names, str) or not isinstance(names, tuple | list):
        raise OdokitInputError(
            f"Expected `{what}` to be a sequence of names from {UNCERTAIN_PARAMETERS}, "
            f"got {names!r}"
        )
    out = tuple(names)
    bad = [n for n in out if n not in UNCERTAIN_PARAMETERS]
    if not out or bad or len(set(out)) != len(out):
        raise OdokitInputError(
            f"Expected `{what}` to be distinct names from {UNCERTAIN_PARAMETERS}, got {list(out)!r}"
        )
    return out


def _as_param_cov(value: ArrayLike, n: int, what: str) -> FloatArray:
    """A symmetric positive semi-definite ``n x n`` matrix, or OdokitInputError naming it."""
    arr = as_finite(value, what)
    if arr.shape != (n, n):
        raise OdokitInputError(
            f"Expected `{what}` to have shape ({n}, {n}) (one row per parameter), got {arr.shape}"
        )
    scale = float(np.max(np.abs(arr))) if arr.size else 0.0
    if scale == 0.0:
        return arr.copy()
    asym = float(np.max(np.abs(arr - arr.T)))
    if asym > 1e-12 * scale:
        raise OdokitInputError(f"Expected `{what}` to be symmetric, got max |C - C^T| = {asym:.3g}")
    sym = 0.5 * (arr + arr.T)
    if not is_psd(sym, _PSD_RTOL):
        lam = np.linalg.eigvalsh(sym)
        raise OdokitInputError(
            f"Expected `{what}` to be positive semi-definite, got an eigenvalue {lam[0]:.3g} "
            f"(the largest is {lam[-1]:.3g})"
        )
    return sym


@dataclass(frozen=True)
class SystematicUncertainty:
    """Covariance of the errors of a robot's calibrated systematic parameters.

    Parameters
    ----------
    names : sequence of str
        Parameters from :data:`UNCERTAIN_PARAMETERS`, in the order of ``cov``'s rows:
        ``left_scale``, ``right_scale`` (fractions: the wheel truly travels ``1 + e`` times
        the distance odometry computes) and ``wheel_base`` (m: true minus used).
    cov : array_like, shape (n, n)
        ``Sigma_p``, the total covariance of the parameter error of a run (derivation 2):
        the calibration's own parameter covariance plus the between-set covariance.
    between : array_like, shape (n, n), optional
        The between-set part of ``cov`` (reported; ``cov - between`` must stay positive
        semi-definite). Zero if omitted.
    sets : int, optional
        The number of recording sets the between-set part was estimated from.

    Examples
    --------
    A wheel-base uncertainty of 0.5 mm on a 0.2 m robot after a full turn on the spot
    (Kelly's heading sensitivity ``-dtheta / B``): heading sd ``2 pi 0.5e-3 / 0.2``.

    >>> u = SystematicUncertainty(("wheel_base",), [[0.5e-3**2]])
    >>> p = systematic_covariance([-0.2 * math.pi], [0.2 * math.pi], 0.2, u)
    >>> round(float(np.sqrt(p[-1, 2, 2])), 6), round(2 * math.pi * 0.5e-3 / 0.2, 6)
    (0.015708, 0.015708)
    """

    names: tuple[str, ...]
    cov: FloatArray
    between: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    sets: int | None = None

    def __post_init__(self) -> None:
        names = _as_names(self.names)
        object.__setattr__(self, "names", names)
        n = len(names)
        cov = _as_param_cov(self.cov, n, "cov")
        object.__setattr__(self, "cov", cov)
        empty = self.between is None or np.size(self.between) == 0
        bt = _as_param_cov(np.zeros((n, n)) if empty else self.between, n, "between")
        if not is_psd(cov - bt, 1e-8):
            raise OdokitInputError(
                "Expected `between` to be part of `cov` (cov - between positive "
                "semi-definite), got a between-set covariance larger than the total"
            )
        object.__setattr__(self, "between", bt)
        if self.sets is not None and (
            isinstance(self.sets, bool) or not isinstance(self.sets, int | np.integer)
        ):
            raise OdokitInputError(f"Expected `sets` to be a whole number, got {self.sets!r}")
        if self.sets is not None and self.sets < 1:
            raise OdokitInputError(f"Expected `sets` to be >= 1, got {self.sets!r}")

    @property
    def calibration(self) -> FloatArray:
        """The calibration fit's part of ``cov`` (``cov - between``)."""
        out: FloatArray = self.cov - self.between
        return out

    @property
    def sd(self) -> dict[str, float]:
        """Standard deviation of each parameter error, by name."""
        return {
            n: math.sqrt(max(float(v), 0.0))
            for n, v in zip(self.names, np.diag(self.cov), strict=True)
        }

    @property
    def between_sd(self) -> dict[str, float]:
        """Standard deviation of each parameter's between-set part, by name."""
        return {
            n: math.sqrt(max(float(v), 0.0))
            for n, v in zip(self.names, np.diag(self.between), strict=True)
        }

    def as_dict(self) -> dict[str, object]:
        return {
            "names": list(self.names),
            "cov": self.cov.tolist(),
            "between": self.between.tolist(),
            "sets": self.sets,
            "sd": self.sd,
        }


def pose_sensitivity(traj: Trajectory, names: tuple[str, ...]) -> FloatArray:
    """``S_k = d pose_k / d p`` of a wheel trajectory, shape (N + 1, 3, n) (derivation 1)."""
    # imported here: odokit.core.systematic -> kelly -> dead_reckoning imports this module
    from odokit.core.systematic import sensitivities

    sens = sensitivities(traj, tuple(names))
    return np.stack([sens[n] for n in names], axis=-1)


def _quadratic(s: FloatArray, cov: FloatArray) -> FloatArray:
    """``S Sigma S^T`` for a history of sensitivities (N + 1, 3, n) (derivation 2)."""
    out: FloatArray = np.einsum("kia,ab,kjb->kij", s, cov, s, optimize=True)
    return 0.5 * (out + np.swapaxes(out, 1, 2))


def continue_sensitivity(s_local: FloatArray, poses: FloatArray, s0: ArrayLike) -> FloatArray:
    """Derivation 3: ``S_k = T(p_k - p_0) S_0 + S_local,k`` for every sample of a chunk.

    ``s_local`` (N + 1, 3, n): the chunk's sensitivities from zero
    (:func:`pose_sensitivity`); ``poses`` (N + 1, 3) its poses; ``s0`` (3, n): the
    sensitivity the previous chunk (or a filter's last fix) ended with.
    """
    s_0 = np.asarray(s0, dtype=float)
    d = poses[:, :2] - poses[0, :2]
    out: FloatArray = s_local + s_0[None]
    out[:, 0, :] -= d[:, 1, None] * s_0[None, 2, :]  # T(d) = [[1, 0, -dy], [0, 1, dx], 0 0 1]
    out[:, 1, :] += d[:, 0, None] * s_0[None, 2, :]
    return out


def systematic_covariance(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float,
    uncertainty: SystematicUncertainty,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    *,
    sensitivity0: ArrayLike | None = None,
) -> FloatArray:
    """``S_k Sigma_p S_k^T`` after every sample of a wheel log, shape (N + 1, 3, 3).

    What :func:`odokit.dead_reckon` adds to the covariance history of a robot with a
    systematic uncertainty (derivation 2); ``sensitivity0`` (3, n) continues a chunk
    (derivation 3).
    """
    if not isinstance(uncertainty, SystematicUncertainty):
        raise OdokitInputError(
            "Expected `uncertainty` to be a SystematicUncertainty, got "
            f"{type(uncertainty).__name__}"
        )
    traj = Trajectory.from_wheels(d_left, d_right, wheel_base, pose0)
    s = history(traj, uncertainty, sensitivity0)
    return _quadratic(s, uncertainty.cov)


def history(
    traj: Trajectory, uncertainty: SystematicUncertainty, sensitivity0: ArrayLike | None = None
) -> FloatArray:
    """The sensitivity history (N + 1, 3, n) of a wheel trajectory, continued from
    ``sensitivity0`` (3, n; zero if omitted) by derivation 3."""
    s = pose_sensitivity(traj, uncertainty.names)
    if sensitivity0 is None:
        return s
    s0 = as_finite(sensitivity0, "sensitivity0")
    n = len(uncertainty.names)
    if s0.shape != (3, n):
        raise OdokitInputError(
            f"Expected `sensitivity0` to have shape (3, {n}) (pose by parameter), got {s0.shape}"
        )
    return continue_sensitivity(s, traj.poses, s0)


def consider_update(
    pose: ArrayLike,
    p_random: ArrayLike,
    sensitivity: ArrayLike,
    uncertainty: SystematicUncertainty,
    z: ArrayLike,
    r: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Schmidt (consider) update of a pose with a full-pose fix (derivation 4).

    Parameters
    ----------
    pose : array_like, shape (3,)
        The predicted pose.
    p_random : array_like, shape (3, 3)
        Its covariance from the random errors (and earlier fixes), ``P_random``.
    sensitivity : array_like, shape (3, n)
        ``S``: the pose error per unit parameter error; ``C = S Sigma_p``.
    uncertainty : SystematicUncertainty
        ``Sigma_p`` (never updated).
    z : array_like, shape (3,)
        The fix, ``[x, y, theta]``.
    r : array_like, shape (3, 3)
        The fix's noise covariance (positive definite with ``P``).

    Returns
    -------
    pose, p_random, sensitivity
        The updated state; the pose covariance is ``p_random + S Sigma_p S^T``.
    """
    x = as_finite(pose, "pose")
    pr = as_finite(p_random, "p_random")
    s = as_finite(sensitivity, "sensitivity")
    zz = as_finite(z, "z")
    rr = as_finite(r, "r")
    cov = pr + s @ uncertainty.cov @ s.T
    innov = zz - x
    innov[2] = math.remainder(float(innov[2]), 2.0 * math.pi)
    k = np.linalg.solve((cov + rr).T, cov.T).T  # K = P (P + R)^-1
    ik = np.eye(3) - k
    p_new = ik @ pr @ ik.T + k @ rr @ k.T
    return x + k @ innov, 0.5 * (p_new + p_new.T), ik @ s
