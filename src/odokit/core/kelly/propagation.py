"""Kelly's general linearized error propagation: any trajectory, any error model.

Model (Kelly 2002)
------------------
Odometry integrates a distance ``s`` and a heading ``theta`` (integrated heading, Kelly
section 3.2); errors ``(ds_err, dtheta_err)`` in those inputs propagate to the pose by the
transition matrix ``Phi(t, tau) = [[1, 0, -(y(t) - y(tau))], [0, 1, x(t) - x(tau)],
[0, 0, 1]]`` (a function of the end points only) and the input matrix
``G(tau) = [[cos theta, 0], [sin theta, 0], [0, 1]]``::

    P(t) = Phi(t, 0) P(0) Phi(t, 0)^T + int Phi(t, tau) G Q G^T Phi(t, tau)^T dtau   (eq. 9)

A trajectory is a sequence of samples, each a constant-curvature arc of length ``ds`` and
turn ``dtheta`` lasting ``dt``. Every error source gives, for each sample, the variances of
its input errors accumulated over the sample, spread uniformly along it; the integral of
eq. 9 over the sample is then exact (the arc moments of :mod:`odokit.core._moments`)
and the samples are composed with ``Phi`` by the blocked sums of
:mod:`odokit.core.dead_reckoning`: O(N), accurate far from the origin. Independent sources add.

Chong & Kleeman's wheel noise (:class:`WheelNoise`) is one source among others;
alone it gives exactly :func:`odokit.dead_reckon`'s covariance.

Direct-heading odometry (a compass measures the heading, Kelly section 3.1) is
:func:`propagate_direct`: heading errors do not accumulate, ``Phi = I`` for position.

Units: distance m, heading rad, time s. Densities per unit time: gyro rad^2/s, compass
rad^2 s; encoder ``alpha`` in m (``sigma_vv = alpha |V|``, so ``alpha |ds|`` m^2 over a
sample). World-frame covariances; theta accumulated.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_finite,
    as_nonnegative_scalar,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import input_covariance_body
from odokit.core.dead_reckoning import DeadReckoning
from odokit.core.engine import accumulate_covariance, use_kernel
from odokit.core.error_model import (
    Densities,
    DensitySource,
    ErrorModel,
    ErrorSource,
    WheelNoise,
    as_error_model,
)
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = [
    "initial_response",
    "input_response",
    "input_transition_matrix",
    "propagate",
    "propagate_direct",
    "transition_matrix",
]


# ------------------------------------------------------------------------------- engine
def transition_matrix(pose_t: ArrayLike, pose_tau: ArrayLike) -> FloatArray:
    """Kelly's ``Phi(t, tau)`` for integrated-heading odometry (section 3.2), shape (..., 3, 3).

    It depends on the two end points only.

    >>> transition_matrix([1.0, 2.0, 0.3], [0.0, 0.5, 0.0]).tolist()
    [[1.0, 0.0, -1.5], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]]
    """
    pt = as_finite(pose_t, "pose_t")
    pu = as_finite(pose_tau, "pose_tau")
    d = pt[..., :2] - pu[..., :2]
    out = np.zeros((*d.shape[:-1], 3, 3))
    out[..., 0, 0] = out[..., 1, 1] = out[..., 2, 2] = 1.0
    out[..., 0, 2] = -d[..., 1]
    out[..., 1, 2] = d[..., 0]
    return out


def input_transition_matrix(pose_t: ArrayLike, pose_tau: ArrayLike) -> FloatArray:
    """``Phi(t, tau) G(tau)``: how a (distance, heading) input error at ``tau`` moves the pose
    at ``t`` (Kelly section 2.3), shape (..., 3, 2)."""
    pu = as_finite(pose_tau, "pose_tau")
    g = np.zeros((*pu.shape[:-1], 3, 2))
    g[..., 0, 0] = np.cos(pu[..., 2])
    g[..., 1, 0] = np.sin(pu[..., 2])
    g[..., 2, 1] = 1.0
    out: FloatArray = transition_matrix(pose_t, pose_tau) @ g
    return out


def initial_response(traj: Trajectory, cov0: ArrayLike | None) -> FloatArray:
    """``Phi(t, 0) P(0) Phi(t, 0)^T`` at every sample: path independent (Kelly 2.4)."""
    c0 = as_cov(cov0, "cov0")
    with overflow_guard():
        d = traj.poses[:, :2] - traj.poses[0, :2]
        out = _sym.to_matrix(
            _sym.transition(
                tuple(np.full(traj.n + 1, v) for v in _sym.from_matrix(c0)),  # type: ignore[arg-type]
                d[:, 0],
                d[:, 1],
            )
        )
    return finite_result(out, "covariance", _inputs(traj, ErrorModel()))


def _split(model: ErrorModel) -> tuple[list[DensitySource], list[ErrorSource]]:
    dens: list[DensitySource] = [s for s in model.sources if isinstance(s, DensitySource)]
    return dens, [s for s in model.sources if not isinstance(s, DensitySource)]


def _densities(traj: Trajectory, sources: list[DensitySource]) -> Densities:
    """Sum of the density sources' per-sample input variances (eq. 9 is linear in Q)."""
    q = [np.zeros(traj.n) for _ in range(3)]
    for s in sources:
        for acc, v in zip(q, s.densities(traj), strict=True):
            acc += v
    return q[0], q[1], q[2]


def _increments(traj: Trajectory, model: ErrorModel) -> tuple[FloatArray, FloatArray | None]:
    dens, other = _split(model)
    q = _densities(traj, dens)
    body = input_covariance_body(traj.ds, traj.dtheta, *q)
    h0 = traj.poses[:-1, 2]
    inc = np.array(_sym.rotate(body, np.cos(h0), np.sin(h0)))
    cur: FloatArray | None = None
    for s in other:
        inc += s.increments(traj)
        c = s.current(traj)
        if c is not None:
            cur = c if cur is None else cur + c
    return inc, cur


def input_response(traj: Trajectory, model: ErrorSource | ErrorModel) -> FloatArray:
    """The input part of eq. 9 at every sample (zero initial covariance), (N + 1, 3, 3)."""
    return propagate(traj, model, None).covs


def propagate(
    traj: Trajectory,
    model: ErrorSource | ErrorModel,
    cov0: ArrayLike | None = None,
    *,
    engine: str = "auto",
) -> DeadReckoning:
    """Poses and covariance at every sample, integrated-heading odometry (Kelly eq. 9/11).

    ``engine`` as in :func:`odokit.dead_reckon` ("numba" runs a compiled sample-by-sample
    recursion; sources with terms at sample points, such as quantization, always take the
    numpy path).

    Examples
    --------
    Chong & Kleeman's Table 1 (II) through the general engine:

    >>> t = Trajectory.from_wheels([3.0], [1.0], 0.4)
    >>> r = propagate(t, WheelNoise(0.003, 0.002))
    >>> np.round(np.sqrt(np.diag(r.cov)), 6).tolist()
    [0.003473, 0.006494, 0.013919]
    """
    c0 = as_cov(cov0, "cov0")
    m = as_error_model(model)
    with overflow_guard():
        covs = _engine(traj, m, c0, engine)
    # the sources' terms at sample points do not run on to the end: check every sample
    finite_result(covs, "covariance", _inputs(traj, m), _GROWTH)
    return DeadReckoning(traj.poses, covs)


_GROWTH = " (variances grow as the densities times |d|^3 / wheel_base^2 or the durations)"


def _inputs(traj: Trajectory, model: ErrorModel, *extra: str) -> str:
    """The inputs a covariance of ``traj`` and ``model`` is computed from (for messages)."""
    path = ("d_left", "d_right", "wheel_base") if traj.wheel_base is not None else ("ds", "dtheta")
    time = ("dt", "speed") if traj.dt is not None else ()
    return named(*path, *time, *model.parameters(), *extra, "cov0")


def _engine(traj: Trajectory, m: ErrorModel, c0: FloatArray, engine: str) -> FloatArray:
    dens, other = _split(m)
    if not other and use_kernel(engine, traj.n):
        from odokit.core._kernels import covariance_history

        out: FloatArray = covariance_history(
            traj.ds, traj.dtheta, _densities(traj, dens), traj.poses, np.array(_sym.from_matrix(c0))
        )
        return out
    inc, cur = _increments(traj, m)
    covs = accumulate_covariance(traj.poses, inc, c0)
    if cur is not None:
        covs = np.ascontiguousarray(covs)
        covs[1:] += _sym.to_matrix(tuple(cur))
    return covs


def propagate_direct(
    traj: Trajectory,
    encoder_alpha: float = 0.0,
    compass_density: float = 0.0,
    cov0: ArrayLike | None = None,
    compass_variance: float | None = None,
    k_left: float = 0.0,
    k_right: float = 0.0,
) -> DeadReckoning:
    """Direct-heading odometry: distance from encoders, heading from a compass (Kelly 3.1).

    Position covariance by eq. 10 (``Phi = I``: heading errors do not accumulate): the
    encoder's ``alpha |ds|`` (plus the wheel noise's distance part, ``(k_L^2 |L| + k_R^2
    |R|) / 4``) along the path and the compass's white error of density ``compass_density``
    (rad^2 s), which moves the position across the path by ``V dtheta dt``. The heading's
    variance is one compass reading's, ``compass_variance`` (default: the density over the
    last sample's duration); its correlation with the position is zero to first order.
    The initial position covariance is carried unchanged; the initial heading's is not
    (the compass re-measures it).
    """
    c0 = as_cov(cov0, "cov0")
    a = as_nonnegative_scalar(encoder_alpha, "encoder_alpha")
    cd = as_nonnegative_scalar(compass_density, "compass_density")
    noise = WheelNoise(k_left, k_right)
    vt = (
        None
        if compass_variance is None
        else as_nonnegative_scalar(compass_variance, "compass_variance")
    )
    if cd > 0.0:
        dt = traj.durations("compass_density")
        if np.any((dt <= 0.0) & (traj.ds != 0.0)) or (vt is None and np.any(dt <= 0.0)):
            raise OdokitInputError(
                "`compass_density` needs sample durations > 0 where ds != 0 (everywhere "
                "unless `compass_variance` is given)"
            )
    with overflow_guard():
        covs = _direct(traj, a, cd, noise, c0, vt)
    names = _inputs(traj, ErrorModel((noise,)), "encoder_alpha", "compass_density")
    finite_result(covs, "covariance", names, _GROWTH)
    return DeadReckoning(traj.poses, covs)


def _direct(
    traj: Trajectory, a: float, cd: float, noise: WheelNoise, c0: FloatArray, vt: float | None
) -> FloatArray:
    """Kelly eq. 10 over every sample (validated inputs; durations > 0 where they divide)."""
    from odokit.core._moments import arc_moments

    q_ss = a * np.abs(traj.ds)
    if noise.k_left or noise.k_right:
        q_ss = q_ss + noise.densities(traj)[0]
    m = arc_moments(traj.dtheta)
    q_c = np.zeros_like(q_ss)
    if cd > 0.0:
        dt = traj.durations("compass_density")
        moving = traj.ds != 0.0
        q_c[moving] = cd * traj.ds[moving] ** 2 / dt[moving]  # V^2 C dt
    z = np.zeros_like(q_ss)
    body = (  # Kelly eq. 10 over each arc, start frame: G = [[c, -V s], [s, V c]]
        q_ss * m["cc"] + q_c * m["ss"],
        (q_ss - q_c) * m["cs"],
        z,
        q_ss * m["ss"] + q_c * m["cc"],
        z,
        z,
    )
    h0 = traj.poses[:-1, 2]
    u = np.array(_sym.rotate(body, np.cos(h0), np.sin(h0)))
    covs = np.zeros((traj.n + 1, 3, 3))
    covs[:, :2, :2] = c0[:2, :2]
    covs[1:, 0, 0] += np.cumsum(u[0])
    covs[1:, 0, 1] += np.cumsum(u[1])
    covs[1:, 1, 1] += np.cumsum(u[3])
    covs[1:, 1, 0] = covs[1:, 0, 1]
    covs[0] = c0
    if traj.n and (vt is not None or cd > 0.0):
        covs[1:, 2, 2] = vt if vt is not None else cd / traj.durations("compass_density")
    return covs
