"""Clock alignment of a run's ground truth with its encoders, from headings and distances.

Convention
----------
A run's time column ``t`` (s) is the encoders' clock: the ticks of row ``j`` are those of
the cycle ending at ``t[j]``. The ground-truth (GT) row ``i``, stamped ``t_i`` on the GT
clock (the same column), is the pose the robot had at *encoder* time

    ``tau_i = t_i + offset + rate * (t_i - t_0)``,   ``t_0 = t[0]`` (the first GT sample),

so ``offset > 0`` (s) means the GT leads the encoders (its row shows the pose the
odometry reaches ``offset`` later) and ``rate`` (dimensionless; ``1e-3`` is 1 ms per s)
is the GT clock's rate error relative to the encoders'. Headings are in rad, distances
in m.

Model
-----
Two channels compare GT changes over windows of ``lag`` rows with the odometry's at the
shifted times. The odometry's heading ``theta_odo`` (the running sum of
``(d_right - d_left) / wheel_base``) and distance travelled ``s_odo`` (the running sum of
``(d_left + d_right) / 2``, signed) are known at the encoder rows and linear in encoder
time between them (constant wheel rates within a cycle, the arcs of
:mod:`odokit.core.kinematics`):

    ``theta_gt[i + lag] - theta_gt[i] = k_h * (theta_odo(tau_{i + lag}) - theta_odo(tau_i))``
    ``f_i = k_d * (s_odo(tau_{i + lag}) - s_odo(tau_i))``

each up to a residual, with ``f_i`` the GT displacement over the window along the GT's
mid heading ``(theta_gt[i] + theta_gt[i + lag]) / 2`` (forward component), divided by
``sinc`` of half the window's GT turn (the chord of an arc to its length). The heading
scale ``k_h`` absorbs a wheel-base error, the distance scale ``k_d`` the wheel diameters'
mean error. Differencing removes the slowly accumulating odometry errors (and the GT's
reference pose). Only windows whose two ends map inside the encoders' time span are
used. The heading channel determines the offset where the turn rate changes, the
distance channel where the speed changes: a straight line starting in motion, speeding
up and stopping has an offset too (and needs one: an offset ``tau`` moves the GT's
origin by the start velocity times ``tau``). The channels are fitted jointly over
``(offset, rate, k_h, k_d)``, each channel's residuals divided by its own residual rms
(re-estimated over three passes): a coarse grid over offsets in ``+-max_offset`` (rate
0, scales by linear least squares) then :func:`scipy.optimize.least_squares`.

Standard errors
---------------
The residuals are correlated: windows ``i`` and ``i + lag`` share a GT sample
(differenced white noise is a moving average of order ``lag``), overlapping windows share
odometry noise and the two channels share GT samples. The covariance is a sandwich
``A^-1 M A^-1`` (``A = J^T J``, ``J`` the weighted residuals' Jacobian), each parameter's
variance the larger of two estimates of the meat ``M``: (a) stationary, ``M = sum_c,c'
sum_|h|<=lag gamma_cc'(h) sum_i J_c,i J_c',(i+h)^T`` with the residuals' auto- and
cross-covariances ``gamma``, scaled by ``n / (n - p)`` (``n`` residuals, ``p``
parameters); (b) blocks, the outer products of the scores ``sum_c J_c,i e_c,i`` summed
over contiguous blocks of ``block`` windows, scaled by ``G / (G - p)`` for ``G`` blocks,
which also holds when the noise is larger during turns (slip) but is itself noisy when
few blocks hold turns (how well these standard errors cover on synthetic runs:
``docs/calibration.md``, "Clock alignment").

Which runs are fitted
---------------------
The heading channel is used when the odometry heading spans at least ``min_turn``
(default 0.1 rad, 5.7 degrees), the distance channel when the odometry's path length
(the sum of ``|d_left + d_right| / 2``) is at least ``min_distance`` (default 0.2 m: at
1 mm GT noise, a few hundred times the noise). A channel whose fitted scale is outside
``[0.5, 2]`` or has a relative standard error above 5 % is dropped and the rest refitted:
the GT and the odometry do not agree above the noise there (the odometry's own heading
wiggles on a straight line, say), and an offset fitted to them would be meaningless
whatever its standard error. A run left with no channel has offset and rate 0 and
infinite standard errors (:attr:`ClockFit.determined` is False); a direction of the
parameters the data do not determine at all (a singular ``A``) also gets infinite
standard errors.

The rate needs speed or turn-rate changes far apart in time. With ``rate=None`` (the
default) it is fitted only on runs lasting at least 30 s and fixed at 0 on shorter ones:
on a run of a few seconds (a turn on the spot) the rate absorbs any difference between
the lags at the turn's start and end (the GT's and the motors' dynamic lags are not pure
delays), giving rates of percents that no clock has. The price: with the rate fixed,
the offset is an average over the run's speed and turn-rate changes, and a real rate
error ``r`` biases it by up to ``r`` times the run's duration (rates of about -1e-3, as
fitted on the bundled December runs, are up to 20 ms over a 20 s run).
"""

from __future__ import annotations

from odokit.calibration.clock._align import (
    AlignedRun,
    ClockFit,
    align_run,
    estimate_clock,
    estimate_clocks,
)

__all__ = ["AlignedRun", "ClockFit", "align_run", "estimate_clock", "estimate_clocks"]
