"""Numerical kernels shared by the simulator and the identification methods."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _solve_in_place(matrix, vector):
    """Gaussian elimination with partial pivoting on a small dense system (both overwritten)."""
    size = vector.size
    for column in range(size):
        pivot = column
        for row in range(column + 1, size):
            if abs(matrix[row, column]) > abs(matrix[pivot, column]):
                pivot = row
        if pivot != column:
            for k in range(size):
                matrix[column, k], matrix[pivot, k] = matrix[pivot, k], matrix[column, k]
            vector[column], vector[pivot] = vector[pivot], vector[column]
        for row in range(column + 1, size):
            factor = matrix[row, column] / matrix[column, column]
            for k in range(column, size):
                matrix[row, k] -= factor * matrix[column, k]
            vector[row] -= factor * vector[column]
    for row in range(size - 1, -1, -1):
        total = vector[row]
        for k in range(row + 1, size):
            total -= matrix[row, k] * vector[k]
        vector[row] = total / matrix[row, row]


@numba.njit(cache=True)
def newmark_sweep(mass, base_damping, base_stiffness, g, f, h, axle_stiffness, axle_damping,
                  load, step, beta, gamma, q, v, a):
    """Newmark-beta steps of ``M q'' + C(t) q' + K(t) q = F(t)`` with low-rank coupling.

    ``M``, ``C0``, ``K0`` are diagonal (``mass``, ``base_damping``, ``base_stiffness``, (d,)) and

        C(t) = C0 - sum_a c_a f_a g_a^T,   K(t) = K0 - sum_a k_a f_a g_a^T + sum_a c_a f_a h_a^T

    with per-axle vectors ``g, f, h`` (T, m, d) at the new times t_1 .. t_T, axle stiffness
    ``k_a`` and damping ``c_a`` (m,), and load ``F`` (T, d). ``q, v, a`` (d,) are the state at
    t_0 and are updated in place; ``step`` is h (s), ``beta, gamma`` the Newmark parameters.

    Returns (T, d) arrays of q, q', q'' at t_1 .. t_T.

    The update is the textbook scheme: predictors from (q, q', q'') at t_n, then the
    acceleration at t_{n+1} from ``(M + gamma h C + beta h^2 K) a = F - C v~ - K q~``. The sweep
    is sequential by nature, so it runs compiled; the per-axle vectors and loads it reads are
    computed for a whole chunk of steps at once with numpy.
    """
    steps, d = load.shape
    axles = g.shape[1]
    out_q = np.empty((steps, d))
    out_v = np.empty((steps, d))
    out_a = np.empty((steps, d))
    q_pred = np.empty(d)
    v_pred = np.empty(d)
    effective = np.empty((d, d))
    rhs = np.empty(d)
    c_q, c_v = (0.5 - beta) * step * step, (1.0 - gamma) * step
    w_c, w_k = gamma * step, beta * step * step
    for n in range(steps):
        for i in range(d):
            q_pred[i] = q[i] + step * v[i] + c_q * a[i]
            v_pred[i] = v[i] + c_v * a[i]
        for i in range(d):
            rhs[i] = load[n, i] - base_damping[i] * v_pred[i] - base_stiffness[i] * q_pred[i]
            for j in range(d):
                effective[i, j] = 0.0
            effective[i, i] = mass[i] + w_c * base_damping[i] + w_k * base_stiffness[i]
        for k in range(axles):
            # the axle's spring-damper force on the predicted state, and its matrix row
            relative = 0.0
            rate = 0.0
            convective = 0.0
            for j in range(d):
                relative += g[n, k, j] * q_pred[j]
                rate += g[n, k, j] * v_pred[j]
                convective += h[n, k, j] * q_pred[j]
            force = axle_stiffness[k] * relative + axle_damping[k] * (rate - convective)
            for i in range(d):
                fi = f[n, k, i]
                if fi == 0.0:
                    continue
                rhs[i] += fi * force
                for j in range(d):
                    effective[i, j] -= fi * ((w_c * axle_damping[k] + w_k * axle_stiffness[k])
                                             * g[n, k, j] - w_k * axle_damping[k] * h[n, k, j])
        _solve_in_place(effective, rhs)
        for i in range(d):
            a[i] = rhs[i]
            q[i] = q_pred[i] + w_k * a[i]
            v[i] = v_pred[i] + w_c * a[i]
            out_q[n, i] = q[i]
            out_v[n, i] = v[i]
            out_a[n, i] = a[i]
    return out_q, out_v, out_a
