"""Numba anchor for issue 13's batch target: B double pendulums integrated with a
``numba.prange``-parallel Dormand-Prince 5(4), one member per loop iteration.

Problem (same as dopri5_double_pendulum.c and case 3 of bench_simulate.py): unit masses
and lengths, g = 9.81, angles from the downward vertical, closed-form accelerations
copied from the C anchor; member b starts at (q0[b], pi/2) at rest, 10 s, rtol 1e-8,
atol 1e-10, 201 output points on np.linspace(0, t_end, n_out).

The integrator reproduces scipy.integrate.solve_ivp(method="RK45") step for step:
- first step from scipy's ``select_initial_step`` (error estimator order 4);
- error norm RMS over components of err / (atol + rtol * max(|y_old|, |y_new|));
- factor = min(10, 0.9 * err**-0.2) on acceptance (10 if err == 0, capped at 1 right
  after a rejection), max(0.2, 0.9 * err**-0.2) on rejection; min_step as in scipy;
- the fifth-order solution uses the B weights and FSAL (f(y_new) is the next K[0]);
- the last step is clipped to t_end;
- t_eval points are filled from scipy's RK45 dense output, y_old + h * (K^T P) @
  [x, x^2, x^3, x^4] with x = (t - t_old) / h, for every t_old < t <= t_new (the
  first point, t = 0, comes from the first step at x = 0, as in solve_ivp).

Run ``python numba_dp.py [B]`` (default B = 10000) for the timing line.
"""
import sys
import time

import numba
import numpy as np
from numba import njit, prange

G = 9.81
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERR_EXP = -1.0 / 5.0  # -1 / (error_estimator_order + 1)

A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array([  # scipy.integrate._ivp.rk.RK45.P
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])


@njit(cache=True, fastmath=False)
def rhs(y, dy):
    """Double pendulum, closed-form accelerations (as in dopri5_double_pendulum.c)."""
    t1, t2, w1, w2 = y[0], y[1], y[2], y[3]
    d = t1 - t2
    s, c = np.sin(d), np.cos(d)
    den = 2.0 - c * c
    dy[0] = w1
    dy[1] = w2
    dy[2] = (-G * np.sin(t1) - G * s * np.cos(t2) - s * (w2 * w2 + w1 * w1 * c)) / den
    dy[3] = s * (2.0 * w1 * w1 + 2.0 * G * np.cos(t1) + w2 * w2 * c) / den


@njit(cache=True, fastmath=False)
def _rms(x):
    acc = 0.0
    for i in range(x.size):
        acc += x[i] * x[i]
    return np.sqrt(acc) / np.sqrt(x.size)


@njit(cache=True, fastmath=False)
def _member(y0, t_end, rtol, atol, t_eval, out):
    """Integrate one member from 0 to t_end; fill out[:, :]; return accepted steps."""
    n = 4
    y = y0.copy()
    y_new = np.empty(n)
    ys = np.empty(n)
    tmp = np.empty(n)
    K = np.empty((7, n))
    rhs(y, K[0])
    # scipy.integrate._ivp.common.select_initial_step (order 4, max_step = inf)
    for i in range(n):
        tmp[i] = atol + np.abs(y[i]) * rtol
    d0 = _rms(y / tmp)
    d1 = _rms(K[0] / tmp)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    f1 = np.empty(n)
    rhs(y + h0 * K[0], f1)
    d2 = _rms((f1 - K[0]) / tmp) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h_abs = min(100 * h0, h1, t_end)

    t = 0.0
    steps = 0
    i_out = 0
    while t < t_end:
        min_step = 10 * np.abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                raise RuntimeError("step size too small")
            t_new = t + h_abs
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = np.abs(h)
            for s in range(1, 6):  # stages 2..6
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    ys[i] = y[i] + acc * h
                rhs(ys, K[s])
            for i in range(n):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * B[j]
                y_new[i] = y[i] + h * acc
            rhs(y_new, K[6])  # FSAL
            for i in range(n):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * E[j]
                tmp[i] = acc * h / (atol + max(np.abs(y[i]), np.abs(y_new[i])) * rtol)
            err = _rms(tmp)
            if err < 1:
                factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err ** ERR_EXP)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** ERR_EXP)
            rejected = True
        steps += 1
        # dense output for t_eval points in (t, t_new] (plus t = 0 on the first step)
        while i_out < t_eval.size and t_eval[i_out] <= t_new:
            x = (t_eval[i_out] - t) / h
            for i in range(n):
                q0, q1, q2, q3 = 0.0, 0.0, 0.0, 0.0
                for j in range(7):
                    q0 += K[j, i] * P[j, 0]
                    q1 += K[j, i] * P[j, 1]
                    q2 += K[j, i] * P[j, 2]
                    q3 += K[j, i] * P[j, 3]
                p = x
                acc = q0 * p
                p *= x
                acc += q1 * p
                p *= x
                acc += q2 * p
                p *= x
                acc += q3 * p
                out[i_out, i] = h * acc + y[i]
            i_out += 1
        t = t_new
        for i in range(n):
            y[i] = y_new[i]
            K[0, i] = K[6, i]
    return steps


@njit(parallel=True, cache=True, fastmath=False)
def _batch(q0, t_end, rtol, atol, t_eval, out, steps):
    for b in prange(q0.size):
        y0 = np.array([q0[b], np.pi / 2, 0.0, 0.0])
        steps[b] = _member(y0, t_end, rtol, atol, t_eval, out[b])


def integrate(q0, t_end=10.0, rtol=1e-8, atol=1e-10, n_out=201):
    """Members start at (q0[b], pi/2) at rest; returns (out (B, n_out, 4), steps (B,))."""
    q0 = np.ascontiguousarray(q0, dtype=np.float64)
    t_eval = np.linspace(0.0, t_end, n_out)
    out = np.zeros((q0.size, n_out, 4))
    steps = np.zeros(q0.size, dtype=np.int64)
    _batch(q0, float(t_end), float(rtol), float(atol), t_eval, out, steps)
    return out, steps


if __name__ == "__main__":
    n_b = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
    t0 = time.perf_counter()
    integrate(np.linspace(0.5, 2.5, 2))
    print(f"compile (or cache load) + tiny batch: {time.perf_counter() - t0:.2f} s")
    q0 = np.linspace(0.5, 2.5, n_b)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        _, st = integrate(q0)
        best = min(best, time.perf_counter() - t0)
    print(f"numba prange DP5(4): B={n_b}, wall={best:.3f} s, steps={int(st.sum())}, "
          f"threads={numba.get_num_threads()}")
