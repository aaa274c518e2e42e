"""nav2 AMCL's odometry noise ``alpha1``-``alpha5``, fitted to odokit's covariance.

nav2's ``amcl`` (``nav2_amcl``, ``robot_model_type: nav2_amcl::DifferentialMotionModel``)
moves its particles once the odometry has moved ``update_min_d`` (0.25 m) or turned
``update_min_a`` (0.2 rad), by the odometry motion model of Thrun, Burgard & Fox,
*Probabilistic Robotics* p. 136, as ``src/motion_model/differential_motion_model.cpp``
implements it. The odometry increment ``delta = (dx, dy, dtheta)`` (odom frame) between
two updates is split into a first rotation, a translation and a second rotation::

    rot1  = atan2(dy, dx) - theta_old     (0 when sqrt(dx^2 + dy^2) < 0.01 m)
    trans = sqrt(dx^2 + dy^2)
    rot2  = dtheta - rot1

and each particle draws zero-mean Gaussian errors of variances (``r1``, ``r2``: the
rotations folded into [0, pi/2], so that backward driving is treated as forward)::

    var(rot1)  = alpha1 r1^2 + alpha2 trans^2
    var(trans) = alpha3 trans^2 + alpha4 (r1^2 + r2^2)
    var(rot2)  = alpha1 r2^2 + alpha2 trans^2

(``alpha5`` is the omnidirectional model's strafe noise; the differential model never
reads it.) To first order the end pose, in the frame of the start pose, is
``(trans cos rot1, trans sin rot1, rot1 + rot2)`` with the Jacobian
``J = [[-trans sin rot1, cos rot1, 0], [trans cos rot1, sin rot1, 0], [1, 0, 1]]``, so
AMCL's covariance of one update is ``J diag(var) J^T`` (:func:`amcl_covariance`), linear in
the alphas.

odokit's covariance of the same update (:func:`odokit_covariance`) is what its odometry
accumulates over that motion: :class:`~odokit.core.online.OdometryEstimator` stepped along
the constant-curvature arc in 100 increments from a zero covariance, in the start frame;
it grows like the distance (Chong & Kleeman eq. 4: variance ``k^2 |d|`` per wheel), AMCL's
like its square, so the two agree only near one step size: the fit is made at AMCL's own
update thresholds, and the export writes them (``update_min_d``, ``update_min_a``).

The fit (:func:`fit_alphas`): non-negative least squares over the motions of
:data:`MOTIONS` (forward 0.25 m; arcs of 0.25 m turning 0.1 and 0.2 rad; turns in place of
0.2 and 0.5 rad; forward 0.5 m), of the entries of ``C_amcl - C_odokit`` each divided by
``sqrt(C_odokit[i, i] C_odokit[j, j])`` (so x, y and theta weigh alike, and correlations
count). Its quality (:class:`AmclFit`): per motion the ratio of AMCL's standard deviation to
odokit's for x, y and theta, and the root mean square of the normalised residuals; AMCL's
model is another shape (no cross-track growth from heading error within one translation,
variances quadratic in the step) and the ratios show where it over- or under-states.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError, OutputError
from odokit.io.outputs import atomic_file, check_output

__all__ = [
    "MOTIONS",
    "AmclFit",
    "amcl_covariance",
    "amcl_yaml",
    "check_ros_name",
    "fit_alphas",
    "odokit_covariance",
    "write_export_yaml",
]

HEADER = "# odokit export nav2-amcl"
UPDATE_MIN_D = 0.25  # m, nav2 amcl's default
UPDATE_MIN_A = 0.2  # rad, nav2 amcl's default
# (distance along the arc m, heading change rad): the representative motions of one update
MOTIONS: tuple[tuple[float, float], ...] = (
    (0.25, 0.0),
    (0.25, 0.1),
    (0.25, 0.2),
    (0.0, 0.2),
    (0.0, 0.5),
    (0.5, 0.0),
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TOPIC = re.compile(r"^(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


def check_ros_name(value: str, what: str, *, topic: bool = False) -> str:
    """``value`` if it is a valid ROS 2 node or frame name (``topic``: a topic name), else
    :class:`OdokitInputError` (so that no YAML is written with it)."""
    pattern = _TOPIC if topic else _NAME
    if not isinstance(value, str) or not pattern.match(value):
        kind = "topic name" if topic else "name (letters, digits, _)"
        raise OdokitInputError(f"Expected `{what}` to be a ROS {kind}, got {value!r}")
    return value


def _fold(a: float) -> float:
    """min(|a|, |a - pi|) for a in (-pi, pi]: AMCL's symmetric treatment of backward."""
    a = math.atan2(math.sin(a), math.cos(a))
    return min(abs(a), abs(math.atan2(math.sin(a - math.pi), math.cos(a - math.pi))))


def _split(dx: float, dy: float, dth: float) -> tuple[float, float, float]:
    trans = math.hypot(dx, dy)
    rot1 = 0.0 if trans < 0.01 else math.atan2(dy, dx)
    return rot1, trans, dth - rot1


def amcl_covariance(alphas: FloatArray, dx: float, dy: float, dth: float) -> FloatArray:
    """AMCL's (linearised) covariance (3, 3) of one update ``(dx, dy, dth)`` given in the
    start pose's frame, for ``alphas`` (alpha1..alpha4; module docstring)."""
    a1, a2, a3, a4 = (float(v) for v in alphas[:4])
    rot1, trans, rot2 = _split(dx, dy, dth)
    r1, r2 = _fold(rot1), _fold(rot2)
    var = np.array(
        [
            a1 * r1 * r1 + a2 * trans * trans,
            a3 * trans * trans + a4 * (r1 * r1 + r2 * r2),
            a1 * r2 * r2 + a2 * trans * trans,
        ]
    )
    J = np.array(
        [
            [-trans * math.sin(rot1), math.cos(rot1), 0.0],
            [trans * math.cos(rot1), math.sin(rot1), 0.0],
            [1.0, 0.0, 1.0],
        ]
    )
    out: FloatArray = (J * var) @ J.T
    return out


def odokit_covariance(
    robot: DiffDrive,
    noise: WheelNoise | SlipNoise | ErrorModel,
    distance: float,
    turn: float,
    steps: int = 100,
) -> tuple[FloatArray, FloatArray]:
    """The end pose (3,) and odokit's covariance (3, 3) of an arc of ``distance`` (m) and
    ``turn`` (rad) from the origin with zero covariance, in ``steps`` equal increments."""
    est = OdometryEstimator(robot, noise)
    b = robot.wheel_base
    dl = (distance - 0.5 * b * turn) / steps
    dr = (distance + 0.5 * b * turn) / steps
    for _ in range(steps):
        est.update_distances(0.02, dl, dr)
    return est.pose, est.cov


@dataclass(frozen=True)
class AmclFit:
    """The fitted ``alphas`` (alpha1..alpha4), the motions, per motion the standard
    deviation ratios AMCL / odokit for x, y, theta (``ratios``, (M, 3)), and ``rms``, the
    root mean square of the normalised covariance residuals."""

    alphas: tuple[float, float, float, float]
    motions: tuple[tuple[float, float], ...]
    ratios: FloatArray
    rms: float

    def report(self) -> str:
        """Lines of text: the fit quality, per motion."""
        lines = [f"AMCL fit to odokit's covariance: rms normalised residual {self.rms:.3f}"]
        lines.append("  motion (m, rad)    std ratio AMCL/odokit: x      y      theta")
        for (d, t), r in zip(self.motions, self.ratios, strict=True):
            cells = "  ".join(f"{v:5.2f}" if math.isfinite(v) else "  -  " for v in r)
            lines.append(f"  {d:5.2f} m {t:5.2f} rad                       {cells}")
        return "\n".join(lines)


def fit_alphas(
    robot: DiffDrive,
    noise: WheelNoise | SlipNoise | ErrorModel,
    motions: tuple[tuple[float, float], ...] = MOTIONS,
) -> AmclFit:
    """AMCL's alpha1..alpha4 that best reproduce odokit's covariance over ``motions``
    (non-negative least squares; module docstring)."""
    from scipy.optimize import nnls

    rows, rhs, cases = [], [], []
    for d, t in motions:
        pose, c = odokit_covariance(robot, noise, d, t)
        s = np.sqrt(np.clip(np.diag(c), 1e-300, None))
        scale = np.outer(s, s)
        basis = [amcl_covariance(np.eye(4)[k], *pose) / scale for k in range(4)]
        for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
            if c[i, i] < 1e-12 * max(c.max(), 1e-300) or c[j, j] < 1e-12 * max(c.max(), 1e-300):
                continue  # an entry odokit says is (nearly) zero: the turn in place's x, y
            rows.append([b[i, j] for b in basis])
            rhs.append(c[i, j] / scale[i, j])
        cases.append((pose, c))
    A, y = np.array(rows), np.array(rhs)
    alphas, _ = nnls(A, y)
    rms = float(np.sqrt(np.mean((A @ alphas - y) ** 2)))
    ratios = np.full((len(motions), 3), np.nan)
    for m, (pose, c) in enumerate(cases):
        ca = amcl_covariance(alphas, *pose)
        for i in range(3):
            if c[i, i] >= 1e-12 * c.max():
                ratios[m, i] = math.sqrt(ca[i, i] / c[i, i])
    a1, a2, a3, a4 = (float(v) for v in alphas)
    return AmclFit((a1, a2, a3, a4), tuple(motions), ratios, rms)


def _num(v: float) -> str:
    """6 significant digits, as a float YAML 1.1 and 1.2 readers both take (``1.0e-06``)."""
    s = repr(float(f"{v:.6g}"))
    if "e" in s and "." not in s.split("e")[0]:
        m, e = s.split("e")
        s = f"{m}.0e{e if e[0] in '+-' else '+' + e}"
    return s


def amcl_yaml(
    fit: AmclFit,
    *,
    node: str = "amcl",
    odom_frame_id: str = "odom",
    base_frame_id: str = "base_link",
    source: str = "",
) -> str:
    """nav2 ``amcl``'s parameter file (ROS 2 YAML) with the fitted alphas."""
    check_ros_name(node, "node")
    check_ros_name(odom_frame_id, "odom_frame_id")
    check_ros_name(base_frame_id, "base_frame_id")
    a = fit.alphas
    lines = [
        HEADER + (f" of {source}" if source else ""),
        "# nav2 amcl's odometry noise (nav2_amcl DifferentialMotionModel, Probabilistic",
        "# Robotics p. 136) fitted to odokit's propagated covariance of one filter update",
        f"# (update_min_d {UPDATE_MIN_D} m, update_min_a {UPDATE_MIN_A} rad: the fit holds at",
        "# these step sizes; AMCL's variances grow with the step squared, odokit's with the",
        "# distance). Fit quality (standard deviation ratios AMCL / odokit per motion):",
        *("# " + ln for ln in fit.report().splitlines()),
        "# alpha5 is the omnidirectional model's; the differential model does not read it.",
        f"{node}:",
        "  ros__parameters:",
        '    robot_model_type: "nav2_amcl::DifferentialMotionModel"',
        f"    alpha1: {_num(a[0])}  # rotation from rotation",
        f"    alpha2: {_num(a[1])}  # rotation from translation",
        f"    alpha3: {_num(a[2])}  # translation from translation",
        f"    alpha4: {_num(a[3])}  # translation from rotation",
        "    alpha5: 0.0",
        f"    update_min_d: {_num(UPDATE_MIN_D)}",
        f"    update_min_a: {_num(UPDATE_MIN_A)}",
        f'    odom_frame_id: "{odom_frame_id}"',
        f'    base_frame_id: "{base_frame_id}"',
    ]
    return "\n".join(lines) + "\n"


def write_export_yaml(
    path: str | Path, text: str, *, force: bool = False, inputs: tuple[str | Path, ...] = ()
) -> Path:
    """Write an export's YAML ``text`` to ``path`` atomically; an existing file is replaced
    only with ``force`` and only if its first line is the same kind of odokit export."""
    p = check_output(path, kind="export-yaml", force=force, inputs=inputs)
    header = text.split("\n", 1)[0].split(" of ", 1)[0]
    if os.path.lexists(p):
        try:
            first = p.read_text().split("\n", 1)[0] if p.is_file() and not p.is_symlink() else ""
        except (OSError, UnicodeDecodeError):
            first = ""
        if not first.startswith(header):
            raise OutputError(
                f"{p} exists and is not an earlier `{header[2:]}`; odokit replaces only "
                "those (with --force): remove it yourself or choose another output"
            )
    with atomic_file(p, force=force, kind="export-yaml") as fh:
        fh.write(text)
    return p
