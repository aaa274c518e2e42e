"""Calibration of any drive's systematic and random parameters from runs with ground truth.

:func:`fit_drive` fits a :class:`~odokit.core.drives.base.Drive`'s ``parameters`` and its
:class:`~odokit.core.drives.base.DriveNoise`'s fields together, with 95 % intervals, and
refuses runs that do not determine them (:mod:`.identifiability`);
:func:`fit_drive_systematic` and :func:`fit_drive_noise` are the two halves;
:func:`coverage_study` the synthetic coverage harness. The differential drive keeps its
own calibration (:mod:`odokit.calibration.trajectory`, :mod:`odokit.calibration.error_fit`);
this one reads only the Drive interface. Results in ``docs/drives.md``.

Derivations
-----------
Notation: a run's readings ``r_k`` (k = 1..N), the odometry ``o_k`` (eq. B1 of
:mod:`odokit.core.drives.base`, from the origin), the ground truth ``g_i`` at some boundaries
with covariance ``N_i`` (white between poses); ``rel(a, b) = (R(theta_a)^T (t_b - t_a),
theta_b - theta_a)``; ``A_a = diag(R(theta_a)^T, 1)``; ``T(d) = [[1, 0, -d_y], [0, 1, d_x],
[0, 0, 1]]``.

1. Windows and residuals. Consecutive ground-truth poses at least ``window`` samples apart
   cut a run into windows ``(a, b]``; the residual of a window is
   ``e = rel(g_a, g_b) - rel(o_a, o_b)``, heading wrapped to (-pi, pi]. The odometry's
   relative pose over a window is a function of the window's readings only (B1 is a group
   action), so its errors are exactly those of the readings inside: windows share no
   reading error, whatever the pose they start from, unless the readings' errors are
   correlated between samples (3b).
2. Sensitivity. With ``S_k = d o_k / d p`` (eq. P3, :func:`~odokit.core.drives
   .parameter_sensitivity`), ``d rel(o_a, o_b) / d p = A_a (S_b - T(o_b - o_a) S_a)``
   (the rotation's derivative moves ``t_b - t_a`` by ``(dy, -dx) d theta_a``, which is
   what ``T`` adds); the residual's Jacobian is its negative.
3. Window covariance under the noise. From Kelly's discrete eq. P2 started at zero,
   ``P_b = T(o_b - o_a) P_a T^T + W_ab`` with ``W_ab`` the window's own errors, so
   ``Cov rel(o_a, o_b) = A_a (P_b - T P_a T^T) A_a^T`` to first order.
   3b. Reading errors correlated between samples break that: a compass's white level
   error ``e_k`` makes the increments' errors ``e_k - e_{k-1}``, so a window's heading
   error is ``e_b - e_a`` (variance ``2 sigma^2`` where eq. 3 gives 0) and neighbouring
   windows share the reading at their boundary. A noise whose errors correlate
   neighbouring windows only gives their covariance over the windows, and with the next
   window, through :meth:`~odokit.core.drives.base.DriveNoise.correlated_window_cov`
   (eqs. C8-C9 of :mod:`odokit.core.drives.correlated`); ``P`` of eq. 3 is then taken
   without them (:meth:`~odokit.core.drives.base.DriveNoise.correlated_cov` subtracted),
   and a chunk's covariance gets the neighbours' off-diagonal blocks. Chunks, one window
   apart, stay independent. Other correlated errors (a gyro's bias random walk, which
   correlates every window) stay in eq. 3: their share of a window is ``P``'s difference,
   their correlation between windows neglected. Drives without correlated errors take
   eq. 3 alone, unchanged.
4. Ground truth. ``rel(g_a, g_b)`` moves by ``J_a n_a + J_b n_b``, ``J_b = A_a``,
   ``J_a = -A_a`` with ``(r_y, -r_x)`` in its third column (``r`` the relative pose): a
   boundary's noise enters the window it ends and the one it starts. The windows are cut
   into chunks of ``chunk`` consecutive windows with one window left out between chunks:
   chunks share neither a reading nor a ground-truth pose and are independent; within one,
   the joint covariance ``V`` is the block-diagonal noise part plus ``G N G^T``. (The
   windows left out cost ``1 / (chunk + 1)`` of the data; they buy small matrices.)
5. Noise terms. Each field ``f_j`` of the noise (a sum of noises: each source's fields)
   alone gives a covariance proportional to ``f_j ** power_j``: 2 for a standard-deviation
   density (every odokit noise), 1 for a variance, detected by doubling the field; the
   fields' covariances must add (checked). So ``V = G + sum_j v_j U_j``, ``v_j = f_j **
   power_j >= 0``, ``U_j`` the covariance per unit ``v_j`` (eq. 3 at a probe value).
6. Likelihood, residuals ``N(0, V)`` per chunk: ``-2 log L = sum log|V| + e^T V^-1 e``
   (6a); gradient ``tr(V^-1 U_j) - w^T U_j w``, ``w = V^-1 e`` (6b); expected information
   ``F_jk = tr(V^-1 U_j V^-1 U_k)`` (6c); Hessian ``-F_jk + 2 w^T U_j V^-1 U_k w`` (6d).
7. Maximum likelihood over ``v >= 0``: projected Newton (Fisher scoring where the Hessian
   is not positive definite); terms at 0 with the gradient pointing out are held; steps
   halved until ``-2 log L`` decreases; stop below a decrease of 1e-6.
8. Intervals of the noise fields: profile likelihood, ``{f: min_others -2 log L(f) -
   (-2 log L_hat) <= chi2_1(0.95)}``, found on the variance scale (invariant: the same
   interval in field units). Each profile point starts the others at their linear
   response ``-F_oo^-1 F_oj`` (8a); the signed root of the excess is nearly linear, so the
   end is sought from the Wald point, extrapolated until bracketed (8b), then by inverse
   quadratic interpolation through the last three points where it falls inside the
   bracket (8d), else the Illinois method (8c). The lower end is 0 when 0 is inside (a
   one-sided interval for a field at its bound; its upper end at the same 3.84, as
   odokit's error-model fit, is a 97.5 % one-sided bound, conservative against the 2.71
   of a 95 % one); the upper end inf when no end lies below 1e6 times the estimate.
9. Systematic parameters: Gauss-Newton on the whitened residuals ``L^-1 e`` (``L L^T = V``
   per chunk), with a truncated pseudo-inverse of the column-scaled Jacobian (singular
   values below 1e-9 of the largest: directions not determined, left at their start).
   ``Cov(p) = (J^T V^-1 J)^+`` and Wald intervals ``p +- 1.96 sd``. When the noise is
   fitted on the same residuals (:func:`fit_drive`) the covariance is not scaled by the
   reduced chi-square: the noise's ML fit makes it 1 by construction, and for Gaussian
   residuals the mean's and the covariance's parameters are orthogonal in the Fisher
   information, so the noise's estimation adds nothing to ``Cov(p)`` to first order.
   With the noise given (:func:`fit_drive_systematic`), ``conservative`` multiplies it by
   the reduced chi-square when that exceeds 1.
10. Identifiability: :mod:`.identifiability`.
11. :func:`fit_drive` alternates 9 (weights from the current noise) and 7 (residuals and
    unit covariances at the current parameters) until no estimate moves by 0.01 of its
    standard error (at most ``ROUNDS``); then the intervals (8) at the final estimates.
12. Coverage: :mod:`.coverage`.
13. Logged runs (``odokit calibrate drive``): :mod:`.logged`.
"""

from __future__ import annotations

from odokit.calibration.drive_fit.coverage import CoverageStudy, coverage_study, simulate_runs
from odokit.calibration.drive_fit.fit import DriveFit, fit_drive
from odokit.calibration.drive_fit.identifiability import MAX_PARAMETER_HALF_WIDTH, MotionCheck
from odokit.calibration.drive_fit.logged import calibration_table, fit_logged_runs
from odokit.calibration.drive_fit.noise import DriveNoiseFit, fit_drive_noise
from odokit.calibration.drive_fit.run import DriveRun, drive_run
from odokit.calibration.drive_fit.systematic import DriveSystematicFit, fit_drive_systematic

__all__ = [
    "MAX_PARAMETER_HALF_WIDTH",
    "CoverageStudy",
    "DriveFit",
    "DriveNoiseFit",
    "DriveRun",
    "DriveSystematicFit",
    "MotionCheck",
    "calibration_table",
    "coverage_study",
    "drive_run",
    "fit_drive",
    "fit_drive_noise",
    "fit_drive_systematic",
    "fit_logged_runs",
    "simulate_runs",
]
