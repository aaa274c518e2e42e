"""Research prototype for issue 12 ("Honest on a real robot").

Contents
--------
1. :func:`estimate_clock_offset` -- the time offset between the ground truth and the
   encoders of one run, by least squares over a sub-sample shift of the heading rate and
   the speed (linear interpolation), with a curvature standard error and half-run estimates.
2. Extra Kelly-style error sources (:class:`TurnSlip`, :func:`along_track_slip`,
   ``GyroNoise`` as a per-time heading term) and a per-run random deviation of the
   systematic parameters (:class:`RandomParameters`), besides the wheel noise of eq. 4.
3. The windowed whole-trajectory likelihood (:func:`build_windows`, :func:`deviance`): the
   relative pose of ground truth over non-overlapping windows compared with odometry's,
   a linear mixed model with fixed effects (systematic parameter corrections, lever arm
   of the tracking marker, per-run clock-offset refinements), per-run random effects and
   per-window covariances linear in the variance parameters; restricted maximum
   likelihood (REML) fit (:func:`fit`) with profile-likelihood intervals
   (:func:`profile_intervals`).
4. :func:`predict_end_covariance` -- the model's covariance of a held-out run's end pose.

Notation. Pose ``p = (x, y, theta)``; error = ground truth minus odometry. ``R(a)`` the 2-D
rotation. Relative parameters ``delta = (dD_L / D_L, dD_R / D_R, dB / B)``.

Derivations (summarised; details at each function)
--------------------------------------------------
Window residual. For a window of samples ``a..b`` (``b = a + W``), odometry's relative
pose in its own start frame is ``q_o = (R(-th_a)(p_b - p_a), th_b - th_a)`` and the ground
truth's the same expression of its (clock-aligned, lever-arm corrected) poses. To first
order ``r = q_gt - q_o = X beta + Z u_run + e`` with

* ``X beta``: ``J_delta delta`` (odometry's sensitivity to the parameters, finite
  differences), ``(R(dth_gt) - I) l`` for the marker lever arm ``l`` (see
  :func:`lever_arm_columns`) and ``(d q_gt / d tau) d tau_run`` for the clock;
* ``Z u_run``: the run's own parameter deviation ``u ~ N(0, S_re)``, ``Z = J_delta``;
* ``e ~ N(0, C_w)``, ``C_w = sum_j v_j U_wj``: every variance parameter ``v_j`` multiplies a
  unit covariance ``U_wj`` (Kelly's eq. 9 is linear in the input densities; the ground-truth
  noise terms are linear in its variances).

Windows are separated by one skipped sample so that no ground-truth sample is shared and
no wheel sample is shared: given the random effects, residuals of different windows are
independent (exactly, for white input noise and white ground-truth noise).
"""

# The prototype by concept; this module re-exports every name, as before the split.
from __future__ import annotations

from honesty_clock import *  # noqa: F403
from honesty_likelihood import *  # noqa: F403
from honesty_prediction import *  # noqa: F403
from honesty_sources import *  # noqa: F403
from honesty_windows import *  # noqa: F403
