"""Standstill-anchored whole-trajectory likelihood for wheeled odometry (issue 12, attempt b).

Idea
----
While the robot stands still (both wheels' ticks zero for >= 5 consecutive samples and the
ground truth (GT) not moving), its pose is constant, so ``e(t_k) = gt(t_k) - odo(t_k)``
at such a point does not depend on how the GT and encoder clocks are aligned. All
standstill points of a run (the midpoint of each standstill interval) are compared jointly.

Notation. Pose ``p = (x, y, theta)``; error = GT minus odometry, heading wrapped to
``(-pi, pi]``. ``Phi(t, s) = [[1, 0, -(y_t - y_s)], [0, 1, x_t - x_s], [0, 0, 1]]``
(Kelly's transition matrix; odometry's positions). Relative parameters
``delta = (dD_L / D_L, dD_R / D_R, dB / B)``.

Derivations
-----------
1. Cross-covariance of the errors at two points (``s <= t``). To first order the error
   obeys ``e(t) = Phi(t, s) e(s) + w(s, t)`` where ``w(s, t) = sum_{s < i <= t} Phi(t, i)
   G_i u_i`` collects the input errors ``u_i`` of the samples after ``s``. For independent
   per-sample input errors (every Kelly density source: eq. 4 wheel noise, heading noise
   per radian, distance noise per metre) ``w(s, t)`` is independent of ``e(s)``, so
   ``Cov(e(t), e(s)) = Phi(t, s) P(s)`` and ``Cov(e(s), e(t)) = P(s) Phi(t, s)^T``, with
   ``P(s)`` the covariance history of :func:`odokit.covariance.kelly.propagate` (zero start
   covariance). Eq. 9 is linear in the input densities, so each source is propagated once
   per run at unit scale and the joint covariance of the ``3K`` stacked errors is a linear
   combination ``sum_j v_j U_j`` of fixed matrices. Verified by Monte Carlo in
   :func:`monte_carlo_cross_check`.
2. GT noise. The GT is given relative to its first sample, so white GT noise ``n_k ~ N(0,
   N)`` at every point and ``n_0`` at the origin enter as ``n_k - Phi(t_k, 0) n_0``:
   ``Cov = delta_kl N + Phi(t_k, 0) N Phi(t_l, 0)^T`` with ``N = diag(s_xy^2, s_xy^2,
   s_th^2)``; the second term correlates all points of a run.
3. The origin is NOT a standstill in this data set (every run starts in motion: the runs
   were cut from continuous recordings). If GT's first sample is taken at encoder time
   ``tau_0``, GT is relative to the true pose ``P_0 ~ m_0 tau_0`` (``m_0`` the start
   velocity, world = start frame), and ``Rel(p, P_0) = (R(-c)(p_xy - (a, b)), theta - c)
   ~ p - Phi(t, 0) P_0``: ``e_k`` gains ``-Phi(t_k, 0) m_0 tau_0``. ``tau_0`` is a per-run
   random start-clock offset ``N(mu_tau, s_tau^2)``: mean a fixed effect, variance a
   rank-one term ``s_tau^2 g_k g_l^T``, ``g_k = Phi(t_k, 0) m_0``. ``m_0`` is GT's velocity
   over its first two samples (0.1 s).
4. Marker lever arm ``l`` (robot frame): the tracked marker's pose relative to its start
   is the axle's plus ``(R(theta_k) - I) l``: fixed-effect columns ``R(theta_k) - I``.
5. Systematic parameters. With the calibrated geometry, the remaining parameter error
   ``delta`` moves every point by ``J(t_k) delta`` (``J`` from
   :func:`odokit.systematic.sensitivities`, converted to relative parameters). The
   calibration estimate's covariance ``Sigma_cal`` enters as ``J_i Sigma_cal J_j^T`` for
   ALL pairs of points of all runs (fixed, always included). A per-set random offset
   ``delta_set ~ N(0, diag(s_d^2, s_d^2, s_b^2))`` adds ``J_i S J_j^T`` for points of the
   same set.
6. Likelihood. Stacked errors ``y ~ N(X beta, V)``, ``V = V_fix + sum_j v_j U_j``; the
   fixed effects are profiled out by generalised least squares and the variances fitted
   by maximum likelihood: ``-2 l = log|V| + r^T V^-1 r + n log(2 pi)``, ``r = y - X
   beta_hat``. Gradient (envelope theorem, ``beta_hat`` stationary):
   ``d(-2 l)/d v_j = tr(V^-1 U_j) - r^T V^-1 U_j V^-1 r``; minimised by L-BFGS-B over
   ``v_j >= 0`` (variances may sit on the boundary). 95 % profile-likelihood intervals:
   deviance rise of ``chi2_1(0.95)``.

7. GT noise is identified by the GT scatter inside the standstill intervals (see
   :func:`standstill_scatter`); with one standstill per run the standstill errors alone
   confound it with every per-run constant error.

Prediction of a held-out run: mean ``X beta_hat``, covariance ``V_fix + sum_j v_j U_j +
X Cov(beta_hat) X^T`` with the per-set term taken marginally (a new set draws a new offset).
"""

# The prototype by concept; this module re-exports every name, as before the split.
from __future__ import annotations

from standstill_blocks import *  # noqa: F403
from standstill_likelihood import *  # noqa: F403
from standstill_montecarlo import *  # noqa: F403
from standstill_rest import *  # noqa: F403
from standstill_sources import *  # noqa: F403
