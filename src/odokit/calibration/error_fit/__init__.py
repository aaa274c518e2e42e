"""Maximum-likelihood fit of a robot's random odometry error model on runs with ground truth.

Per run, the errors (ground truth minus odometry) at the points where the robot stands still
(with the OptiOdom recordings: the end of each run; a run without a standstill falls back to
its last pose) are modelled jointly as ``N(X beta, V)``. ``V`` is a linear combination of the
unit covariances of the robot's error sources (``WheelNoise(k_left, k_right)`` of Chong &
Kleeman eq. 4 and ``SlipNoise(along, turn_along, turn_heading)``, propagated with
:func:`odokit.core.kelly.propagate`), of the ground-truth (GT) noise (identified by the GT
scatter at rest), of a per-run start-clock offset (variance ``tau``; mean ``mu_tau`` a fixed
effect), plus an optional calibration term ``J Sigma_cal J^T``; ``X beta`` holds the fixed
effects (start-clock mean, marker lever arm). The fixed effects are profiled out by GLS, the
variances fitted by maximum likelihood with the analytic gradient (projected Fisher scoring,
L-BFGS-B as the fallback); intervals are profile likelihood; terms are chosen by forward
selection with likelihood-ratio tests. The derivations, numbered 1-12, are below, in one
place; each line of the private modules that implements one cites its number.

Selection (``select=True``, the protocol of ``docs/research/held_out_day/PROTOCOL.md``):
the wheel noise (``k_left``, ``k_right``) and the GT noise (``gt_pos``, ``gt_head``) are
always in. Then, in two stages, the nuisance candidates (``tau``, ``mu_tau``, ``lever``) and
then the robot candidates (``turn_along``, ``turn_heading``, ``along``): within a stage,
forward, adding the candidate with the smallest p-value while ``p < alpha`` (chi-bar-square
for a variance on its boundary, chi-square for fixed effects; derivation 9).

Public face: :func:`fit_error_model`, :class:`ErrorModelFit`, :class:`SelectionStep`,
:data:`TERMS`, :func:`end_error`, :func:`end_prediction`. The private modules, by concept:
``identifiability`` (whether runs determine the model, public), ``_blocks`` (per-run
blocks: derivations 1-5, 7), ``_likelihood`` (6), ``_optimize`` (10,
11), ``_profile`` (8, 9), ``_select`` (the forward selection), ``_windows`` (12), ``_fit``
(the fit and its result).

Derivations
-----------
Notation. Pose ``p = (x, y, theta)``; the error is ground truth (GT) minus odometry, heading
wrapped to ``(-pi, pi]``. ``Phi(t, s) = [[1, 0, -(y_t - y_s)], [0, 1, x_t - x_s], [0, 0, 1]]``
(Kelly's transition matrix, from the odometry's positions). Relative systematic parameters
``delta = (dD_L / D_L, dD_R / D_R, dB / B)``.

While the robot stands still (both wheels' ticks zero for ``MIN_STANDSTILL_SAMPLES``
samples or more and the GT not moving) its pose is constant, so the error there does not
depend on how the GT and encoder clocks are aligned. The error at the midpoint of every
standstill interval is observed; a run without one falls back to its last pose. With
``every`` (seconds), points along the motion are observed too: one every ``every`` seconds
of encoder time and the last pose (none inside a standstill interval), each made
clock-sensitive by derivation 3b.

1. Cross-covariance of the errors at two points ``s <= t``. To first order
   ``e(t) = Phi(t, s) e(s) + w(s, t)``, ``w(s, t) = sum_{s < i <= t} Phi(t, i) G_i u_i``
   made of the input errors after ``s``. For independent per-sample input errors (every
   density source: eq. 4 wheel noise, :class:`~odokit.core.error_model.SlipNoise`),
   ``w(s, t)`` is independent of ``e(s)``, so ``Cov(e(t), e(s)) = Phi(t, s) P(s)`` with
   ``P(s)`` the covariance history of :func:`odokit.core.kelly.propagate` (zero start).
   Kelly's eq. 9 is linear in the input densities: each source is propagated once per run
   at unit scale and the joint covariance of the ``3K`` stacked errors is ``sum_j v_j U_j``.
2. GT noise. The GT is relative to its first sample, so white GT noise ``n_k ~ N(0, N)``
   enters as ``n_k - Phi(t_k, 0) n_0``: ``Cov = delta_kl N + Phi(t_k, 0) N Phi(t_l, 0)^T``,
   ``N = diag(s_xy^2, s_xy^2, s_th^2)``; the second term correlates all points of a run.
3. Start clock. If the GT's first sample is taken at encoder time ``tau_0`` while the robot
   moves with velocity ``m_0`` (:func:`odokit.calibration.runs.start_velocity`), the
   GT is relative to ``P_0 ~ m_0 tau_0`` and ``e_k`` gains ``-Phi(t_k, 0) m_0 tau_0``. With
   ``tau_0 ~ N(mu_tau, s_tau^2)`` per run: the mean is a fixed effect (column ``-g_k``),
   the variance a rank-one term ``s_tau^2 g_k g_l^T``, ``g_k = Phi(t_k, 0) m_0``.
3b. Clock while moving. The clocks are aligned before the fit (offset and rate,
   :mod:`odokit.calibration.clock`); a residual offset ``tau_0`` then moves every GT sample,
   not only the first: the GT at point ``k`` is the pose at encoder time ``t_k + tau_0``,
   ``p(t_k) + v_k tau_0`` with ``v_k`` the velocity there (the odometry's, central
   differences over ``VELOCITY_HALF_WIDTH`` samples each side), relative to ``P_0``.
   So ``g_k = Phi(t_k, 0) m_0 - v_k`` in derivation 3 (``v_k = 0`` at a standstill). The
   residual rate is neglected.
4. Marker lever arm ``l`` (robot frame): the marker's pose relative to its start is the
   axle's plus ``(R(theta_k) - I) l``: fixed-effect columns ``R(theta_k) - I``.
5. Systematic parameters. A remaining parameter error ``delta`` moves every point by
   ``J(t_k) delta`` (:func:`odokit.core.systematic.sensitivities`, relative parameters);
   a calibration covariance ``Sigma_cal`` adds ``J_i Sigma_cal J_j^T`` for all pairs of
   points of all runs.
6. Likelihood. The stacked errors of all runs ``y ~ N(X beta, V)``,
   ``V = D + L L^T`` with ``D = blockdiag_runs(sum_j v_j U_j)`` (the runs are independent)
   and ``L = J Sigma_cal^(1/2)`` (derivation 5, couples all runs). The fixed effects are
   profiled out by generalised least squares, ``beta_hat = (X^T V^-1 X)^-1 X^T V^-1 y``,
   and the variances ``v_j >= 0`` fitted by maximum likelihood:
   ``-2 l = log|V| + r^T V^-1 r + n log(2 pi)``, ``r = y - X beta_hat`` (6a), plus the GT
   scatter at rest (derivation 7): ``sum_c [dof_c log(2 pi s_c^2) + SS_c / s_c^2]`` (6b).
   Gradient (envelope theorem, ``beta_hat`` stationary):
   ``d(-2 l)/d v_j = tr(V^-1 U_j) - w^T U_j w``, ``w = V^-1 r`` (6c), plus
   ``dof_c / s_c^2 - SS_c / s_c^4`` for a GT term (6d). ``V^-1`` is applied through the
   Woodbury identity, ``V^-1 = D^-1 - D^-1 L C^-1 L^T D^-1``, ``C = I + L^T D^-1 L``,
   ``log|V| = log|D| + log|C|`` (6e), so ``tr(V^-1 U_j) = tr(D^-1 U_j) -
   tr(C^-1 (D^-1 L)^T U_j (D^-1 L))`` (6f): everything is per run, and runs with equally
   many points are done at once as stacked small matrices.
7. GT noise is identified by the GT scatter inside the standstill intervals: white GT
   noise of variance ``s_c^2`` makes each coordinate's sum of squares about the interval
   mean ``s_c^2 chi2(n_i - 1)``, independent of the mean (the midpoint sample's share
   neglected). With one standstill per run, the standstill errors alone confound the GT
   noise with every per-run constant error.
8. Profile interval of a parameter ``theta`` (a standard deviation, or a fixed effect):
   the set where ``D_p(theta) = min_{others} -2 l - (-2 l_hat) <= chi2_1(1 - alpha)``.
   The signed root ``r(theta) = sign(theta - theta_hat) sqrt(D_p(theta))`` is nearly linear
   in ``theta``, so the search starts at the Wald point (8a: the inverse expected
   information of the variances, derivation 10; the GLS covariance for the fixed effects),
   extends the step by the ratio of ``r`` to its target until the end is bracketed (8b),
   then solves ``r = sqrt(chi2_1(1 - alpha))`` by the Illinois method (8c).
   Every ``D_p`` refits the other variances from the last solution on that side. A
   variance's lower end is 0 when ``D_p(0) <= chi2_1(1 - alpha)``.
9. Likelihood-ratio tests: ``LR = -2 l_0 + 2 l_1``. A fixed effect with ``q`` columns:
   ``P(chi2_q > LR)``. A variance tested on its boundary (zero): chi-bar-square, the
   50:50 mixture of ``chi2_0`` and ``chi2_1``, so ``p = P(chi2_1 > LR) / 2`` (Self & Liang
   1987).
10. Expected information of the variances on the ``-2 l`` scale (notation of derivation
    6): ``F_jk = tr(V^-1 U_j V^-1 U_k)``, plus ``dof_c / s_c^4`` for a GT term (the
    scatter's share, 6b). With Woodbury ``V^-1 = D^-1 - W C^-1 W^T``, ``W = D^-1 L``:
    ``F_jk = tr(D^-1 U_j D^-1 U_k) - 2 tr(C^-1 W^T U_j D^-1 U_k W)
    + tr(C^-1 W^T U_j W C^-1 W^T U_k W)`` (10a), all from per-run blocks.
11. Projected Fisher scoring: at ``v``, the variances on their bound with a gradient
    pointing out are held; the others take the step ``-F^-1 g`` (10a, 6c), projected onto
    the bounds and halved until ``-2 l`` decreases (11a); stop when the predicted decrease
    ``-g^T step`` is below ``FISHER_TOLERANCE`` (11b). A few iterations suffice where a
    quasi-Newton method needs tens (and scipy's L-BFGS-B pays a BLAS thread start-up per
    iteration on a loaded machine); L-BFGS-B on ``v_j / scale_j^2`` is kept as the fallback
    when scoring does not converge.
12. Windowed relative poses (``every``). Observed points ``i_1 < ... < i_K``
    (the grid of ``every`` seconds, the standstill midpoints, the end) cut a run into windows
    ``(i_{j-1}, i_j]``, ``i_0`` the origin. Each window is observed as the relative pose of its
    end seen from its start (:func:`odokit.core.relative.relative_pose`), the GT's in the GT's
    frame against the odometry's in the odometry's:
    ``r_j = rel(g_{j-1}, g_j) - rel(o_{j-1}, o_j)`` (heading wrapped).
    To first order ``r_j = A_j (e_j - Phi(t_j, t_{j-1}) e_{j-1})``, with
    ``A_j = diag(R(theta_{j-1})^T, 1)`` and ``e_0 = 0``: the error of window ``j`` is the input
    errors inside it (``w(t_{j-1}, t_j)`` of derivation 1) seen in the frame of its start. So
    with ``r = T e``, every unit covariance is ``T U T^T`` (block diagonal for the robot's
    sources: windows do not share input errors; the GT noise couples neighbouring windows and
    the origin's GT noise cancels), the fixed-effect columns ``T X`` and the systematic
    sensitivities ``T J``. The observations themselves are not ``T e``: the relative poses are
    taken from the poses, so a heading error accumulated before a window does not enter it.
    That is why windows, not the world-frame errors at the same points, are fitted: with a point
    every second, 24 synthetic runs at end heading spreads of 0.06-0.12 rad, the world-frame
    errors give ``k_left`` 10 % high and 55 % coverage (its first-order cross-covariances are not
    good enough once the points carry ten times the end points' information); see
    ``docs/research/trajectory_windows/``.

Selection. The wheel noise and the GT noise are always in; then two stages, the nuisance
candidates and then the robot candidates, each forward: the candidate with the smallest p-value
(derivation 9) is added while ``p < alpha``; ties go to the earlier candidate.
"""

from __future__ import annotations

from odokit.calibration.error_fit._blocks import ROBOT_TERMS
from odokit.calibration.error_fit._fit import (
    TERMS,
    ErrorModelFit,
    SelectionStep,
    end_error,
    end_prediction,
    fit_error_model,
)

__all__ = [
    "ROBOT_TERMS",
    "TERMS",
    "ErrorModelFit",
    "SelectionStep",
    "end_error",
    "end_prediction",
    "fit_error_model",
]
