"""Numerical kernels shared by the simulator and the identification methods."""

from __future__ import annotations

import numba
import numpy as np

#: LLVM's fast-math flags the Kalman kernels allow: sums may be reassociated (vectorised) and
#: multiply-adds fused - never the no-NaN / no-infinity assumptions, for the kernels test
#: samples for NaN (a missing value) and the results must stay IEEE.
REASSOCIATE = {"reassoc", "contract", "nsz", "arcp"}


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
            if matrix[row, column] == 0.0:  # sparse rows (bodies off the span) cost nothing
                continue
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
def modal_state_filter(transition, gain, feedthrough, u):
    """Modal displacement and velocity of every mode driven by many modal-input histories.

    Per mode j, ``w_{t+1} = transition_j w_t + gain_j u_t`` and ``s_t = w_t + feedthrough_j
    u_t`` with ``w_0 = 0`` (the beam at rest, its input ramping from zero over the step before
    the first sample): the exact first-order-hold discretisation of
    :func:`movingforce.model.operator.modal_discretisation`.
    ``transition`` (n, 2, 2), ``gain`` and ``feedthrough`` (n, 2), ``u`` (N, n, K) modal inputs
    (m/s^2 per unit modal coordinate). Returns (displacement, velocity), each (N, n, K).
    """
    steps, n, columns = u.shape
    displacement = np.empty_like(u)
    velocity = np.empty_like(u)
    for j in range(n):
        p00, p01 = transition[j, 0, 0], transition[j, 0, 1]
        p10, p11 = transition[j, 1, 0], transition[j, 1, 1]
        b0, b1 = gain[j, 0], gain[j, 1]
        d0, d1 = feedthrough[j, 0], feedthrough[j, 1]
        for c in range(columns):
            w0 = 0.0
            w1 = 0.0
            for t in range(steps):
                value = u[t, j, c]
                displacement[t, j, c] = w0 + d0 * value
                velocity[t, j, c] = w1 + d1 * value
                w0, w1 = p00 * w0 + p01 * w1 + b0 * value, p10 * w0 + p11 * w1 + b1 * value
    return displacement, velocity


# One compiled loop over the time steps, longer than the ~80 lines a function keeps to: the
# coupled assembly, the factorisation and the Newmark update of a step share their work
# arrays, and splitting them into functions called per step would cost more than the step.
@numba.njit(cache=True)
def coupled_newmark_sweep(mass, base_damping, base_stiffness, link_index, link_coef, link_mass,
                          link_stiffness, link_damping, shapes, slopes, contact_index,
                          contact_coef, axle_stiffness, axle_damping, convective_speed,
                          modal_factor, load, step, beta, gamma, q, v, a):
    """Newmark-beta steps of a beam (n modes) coupled to vehicles by contact spring-dampers.

    ``M q'' + C(t) q' + K(t) q = F(t)`` on d coordinates: the n modal displacements, then the
    vehicles' coordinates. The constant part is diagonal (``mass``, ``base_damping``,
    ``base_stiffness``, (d,)) plus, for every link s, ``(m_s, c_s, k_s) b_s b_s^T``: a point mass
    or a spring-damper (a suspension) acting on ``b_s . q``, the sparse row of vehicle
    coordinates ``link_index[s]`` (int) with weights ``link_coef[s]`` (zero weights pad a
    row). Every contact a (m of them: the axles of the sprung vehicles) adds

        C(t) = C0 - sum_a c_a f_a g_a^T,   K(t) = K0 - sum_a k_a f_a g_a^T + sum_a c_a f_a h_a^T
        g_a = (-phi_a, t_a),  f_a = (modal_factor phi_a, -t_a),  h_a = (s_a phi'_a, 0)

    on (modes, vehicle coordinates), with ``t_a`` the sparse row ``contact_index[a]``,
    ``contact_coef[a]`` (for the paper's rigid body: 1 on its bounce, e_a on its pitch).
    ``shapes`` and ``slopes`` (T, m, n) hold phi_a and phi'_a at the new times t_1 .. t_T
    (``slopes`` may be empty when every ``convective_speed`` s_a is 0), ``load`` (T, d) holds F.
    ``q, v, a`` (d,) are the state at t_0 and are updated in place; ``step`` is h (s).

    Returns (T, d) arrays of q, q', q'' at t_1 .. t_T.

    The update is the textbook scheme: predictors from (q, q', q'') at t_n, then the
    acceleration at t_{n+1} from ``(M + gamma h C + beta h^2 K) a = F - C v~ - K q~``. It is
    sequential by nature, so it runs compiled; the shapes and loads it reads are computed for
    a whole chunk of steps at once with numpy. The links' share of the effective matrix is
    constant and assembled once.
    """
    steps, d = load.shape
    axles, modes = shapes.shape[1], shapes.shape[2]
    width = contact_index.shape[1]
    links, link_width = link_index.shape
    convective = slopes.shape[0] > 0
    out_q = np.empty((steps, d))
    out_v = np.empty((steps, d))
    out_a = np.empty((steps, d))
    q_pred = np.empty(d)
    v_pred = np.empty(d)
    base = np.zeros((d, d))
    effective = np.empty((d, d))
    rhs = np.empty(d)
    row = np.empty(d)  # f_a restricted to the modes
    column = np.empty(d)  # the contact's contribution to a row of the effective matrix
    c_q, c_v = (0.5 - beta) * step * step, (1.0 - gamma) * step
    w_c, w_k = gamma * step, beta * step * step
    for i in range(d):
        base[i, i] = mass[i] + w_c * base_damping[i] + w_k * base_stiffness[i]
    for s in range(links):
        weight = link_mass[s] + w_c * link_damping[s] + w_k * link_stiffness[s]
        for r1 in range(link_width):
            for r2 in range(link_width):
                base[link_index[s, r1], link_index[s, r2]] += (
                    link_coef[s, r1] * link_coef[s, r2] * weight)
    for n in range(steps):
        for i in range(d):
            q_pred[i] = q[i] + step * v[i] + c_q * a[i]
            v_pred[i] = v[i] + c_v * a[i]
            rhs[i] = load[n, i] - base_damping[i] * v_pred[i] - base_stiffness[i] * q_pred[i]
            for j in range(d):
                effective[i, j] = base[i, j]
        for s in range(links):
            if link_stiffness[s] == 0.0 and link_damping[s] == 0.0:  # a point mass
                continue
            relative = 0.0
            rate = 0.0
            for r in range(link_width):
                relative += link_coef[s, r] * q_pred[link_index[s, r]]
                rate += link_coef[s, r] * v_pred[link_index[s, r]]
            force = link_stiffness[s] * relative + link_damping[s] * rate
            for r in range(link_width):
                rhs[link_index[s, r]] -= link_coef[s, r] * force
        for k in range(axles):
            ka, ca = axle_stiffness[k], axle_damping[k]
            relative = contact_coef[k, 0] * q_pred[contact_index[k, 0]]
            rate = contact_coef[k, 0] * v_pred[contact_index[k, 0]]
            for r in range(1, width):
                relative += contact_coef[k, r] * q_pred[contact_index[k, r]]
                rate += contact_coef[k, r] * v_pred[contact_index[k, r]]
            for j in range(modes):
                relative -= shapes[n, k, j] * q_pred[j]
                rate -= shapes[n, k, j] * v_pred[j]
            if convective:
                for j in range(modes):
                    rate -= convective_speed[k] * slopes[n, k, j] * q_pred[j]
            force = ka * relative + ca * rate  # on the predicted state
            # the contact's rows (modes and its vehicle) and its column weights
            weight = w_c * ca + w_k * ka
            for j in range(modes):
                row[j] = modal_factor * shapes[n, k, j]
                column[j] = -weight * shapes[n, k, j]
                if convective:
                    column[j] -= w_k * ca * convective_speed[k] * slopes[n, k, j]
            for i in range(modes):
                rhs[i] += row[i] * force
            for r in range(width):
                rhs[contact_index[k, r]] -= contact_coef[k, r] * force
            # effective -= f_a (weight g_a - w_k c_a h_a)^T on the touched rows and columns
            for i in range(modes):
                if row[i] == 0.0:
                    continue
                for j in range(modes):
                    effective[i, j] -= row[i] * column[j]
                for r in range(width):
                    effective[i, contact_index[k, r]] -= row[i] * weight * contact_coef[k, r]
            for r in range(width):
                y, e = contact_index[k, r], contact_coef[k, r]
                for j in range(modes):
                    effective[y, j] += e * column[j]
            for r1 in range(width):
                for r2 in range(width):
                    effective[contact_index[k, r1], contact_index[k, r2]] += (
                        contact_coef[k, r1] * contact_coef[k, r2] * weight)
        _solve_in_place(effective, rhs)
        for i in range(d):
            a[i] = rhs[i]
            q[i] = q_pred[i] + w_k * a[i]
            v[i] = v_pred[i] + w_c * a[i]
            out_q[n, i] = q[i]
            out_v[n, i] = v[i]
            out_a[n, i] = a[i]
    return out_q, out_v, out_a


@numba.njit(cache=True)
def newmark_sweep(mass, base_damping, base_stiffness, shapes, slopes, body, lever,
                  axle_stiffness, axle_damping, convective_speed, modal_factor, load,
                  step, beta, gamma, q, v, a):
    """:func:`coupled_newmark_sweep` for rigid bodies in bounce and pitch (the paper's model).

    Axle a couples the modes to the body whose bounce y is coordinate ``body[a]`` and whose
    pitch theta is the next one, at ``lever[a]`` behind its centre of mass (the contact row
    ``t_a = (1 on y, e_a on theta)``); there are no links. Arguments and results otherwise as
    :func:`coupled_newmark_sweep`.
    """
    axles = body.size
    index = np.empty((axles, 2), dtype=np.int64)
    coef = np.empty((axles, 2))
    for k in range(axles):
        index[k, 0], index[k, 1] = body[k], body[k] + 1
        coef[k, 0], coef[k, 1] = 1.0, lever[k]
    no_index = np.zeros((0, 1), dtype=np.int64)
    no_coef = np.zeros((0, 1))
    none = np.zeros(0)
    return coupled_newmark_sweep(mass, base_damping, base_stiffness, no_index, no_coef, none,
                                 none, none, shapes, slopes, index, coef, axle_stiffness,
                                 axle_damping, convective_speed, modal_factor, load, step, beta,
                                 gamma, q, v, a)


@numba.njit(cache=True)
def _classify_step(smallest, largest, reference, hard_limit):
    """Condition number of a step from the extreme eigenvalues of B^T B, and whether the
    step is left to the SVD (singular, or worse conditioned than ``hard_limit``)."""
    if smallest <= 0.0 or smallest <= 1e-13 * largest:  # more axles than the modes see
        return np.inf, True
    condition = reference / np.sqrt(smallest)
    return condition, condition > hard_limit


@numba.njit(cache=True)
def moving_least_squares(influence, rhs, on_span, reference, hard_limit):
    """Least squares ``B_t P_t = y_t`` at every step t for the axles on the span.

    Parameters
    ----------
    influence : (N, k, n) columns of B_t, one row of modes per axle.
    rhs : (N, n) right-hand sides y_t.
    on_span : (N, k) bool, which columns take part at each step.
    reference : scale of the condition number, ``reference / sigma_min(B_t)``.
    hard_limit : steps with a condition number above this are left for an SVD (flagged).

    Returns
    -------
    forces (N, k) (NaN off the span and at flagged steps), condition (N,) (NaN with no axle on,
    inf for a singular step) and the flags (N,) bool.

    Solved by the normal equations, which lose at most hard_limit^2 * eps of accuracy on the
    steps they keep; sigma_min^2 is the smallest eigenvalue of B^T B (closed form for one and
    two axles).
    """
    steps, axles, modes = influence.shape
    forces = np.full((steps, axles), np.nan)
    condition = np.full(steps, np.nan)
    hard = np.zeros(steps, dtype=np.bool_)
    columns = np.empty(axles, dtype=np.int64)
    gram_storage = np.empty((axles, axles))  # allocated once: no heap traffic per step
    projected_storage = np.empty(axles)
    for t in range(steps):
        count = 0
        for i in range(axles):
            if on_span[t, i]:
                columns[count] = i
                count += 1
        if count == 0:
            continue
        if count <= 2:  # the usual case, in scalars
            i0 = columns[0]
            i1 = columns[count - 1]
            g00 = g01 = g11 = p0 = p1 = 0.0
            for j in range(modes):
                b0 = influence[t, i0, j]
                b1 = influence[t, i1, j]
                g00 += b0 * b0
                g01 += b0 * b1
                g11 += b1 * b1
                p0 += b0 * rhs[t, j]
                p1 += b1 * rhs[t, j]
            if count == 1:
                smallest = g00
                largest = g00
            else:
                largest = 0.5 * (g00 + g11) + np.sqrt(0.25 * (g00 - g11) ** 2 + g01 * g01)
                smallest = (g00 * g11 - g01 * g01) / largest if largest > 0 else 0.0
            condition[t], hard[t] = _classify_step(smallest, largest, reference, hard_limit)
            if hard[t]:
                continue
            if count == 1:
                forces[t, i0] = p0 / g00
            else:
                det = g00 * g11 - g01 * g01
                forces[t, i0] = (g11 * p0 - g01 * p1) / det
                forces[t, i1] = (g00 * p1 - g01 * p0) / det
            continue
        gram = gram_storage[:count, :count]
        projected = projected_storage[:count]
        for a in range(count):
            ia = columns[a]
            total = 0.0
            for j in range(modes):
                total += influence[t, ia, j] * rhs[t, j]
            projected[a] = total
            for b in range(a, count):
                ib = columns[b]
                total = 0.0
                for j in range(modes):
                    total += influence[t, ia, j] * influence[t, ib, j]
                gram[a, b] = total
                gram[b, a] = total
        eigenvalues = np.linalg.eigvalsh(np.ascontiguousarray(gram))
        condition[t], hard[t] = _classify_step(eigenvalues[0], eigenvalues[-1], reference,
                                               hard_limit)
        if hard[t]:
            continue
        _solve_in_place(gram, projected)
        for a in range(count):
            forces[t, columns[a]] = projected[a]
    return forces, condition, hard


#: A pivot of the LDL^T factorisation below this fraction of its diagonal entry is a direction
#: the matrix does not span (round-off of an exact dependence, about 1e-16 relative, with a
#: margin for the covariance recursion's accumulated rounding).
SEMIDEFINITE_PIVOT = 1e-11


# inlined at numba's IR level into the smoother's sweep: no call per step, whose arguments'
# reference counts are taken and dropped on each
@numba.njit(cache=True, inline="always")
def semidefinite_solve(matrix, rhs):
    """Solve ``A X = B`` for symmetric positive semi-definite A (m, m), B (m, r), in place.

    ``matrix`` is overwritten by its LDL^T factor, ``rhs`` by X. Pivots below
    ``SEMIDEFINITE_PIVOT`` times their diagonal entry are taken as zero: their direction is
    dropped, which makes X = A^- B with a generalised inverse of A - the exact solution when
    B lies in the range of A (as the smoother's gain equation does), where LU would stop at
    a singular matrix.
    """
    m = matrix.shape[0]
    pivots = np.empty(m)
    for j in range(m):
        diagonal = matrix[j, j]
        d = diagonal
        for p in range(j):
            d -= matrix[j, p] * matrix[j, p] * pivots[p]
        if not d > SEMIDEFINITE_PIVOT * abs(diagonal):
            pivots[j] = 0.0
            for i in range(j + 1, m):
                matrix[i, j] = 0.0
            continue
        pivots[j] = d
        for i in range(j + 1, m):
            total = matrix[i, j]
            for p in range(j):
                total -= matrix[i, p] * matrix[j, p] * pivots[p]
            matrix[i, j] = total / d
    columns = rhs.shape[1]
    # every column at once, along B's rows (contiguous); each entry's sums run in the same
    # order as column by column
    for i in range(m):  # L y = b
        for p in range(i):
            l_ip = matrix[i, p]
            for c in range(columns):
                rhs[i, c] -= l_ip * rhs[p, c]
    for i in range(m):  # D z = y, zero on the dropped directions
        for c in range(columns):
            rhs[i, c] = rhs[i, c] / pivots[i] if pivots[i] > 0.0 else 0.0
    for i in range(m - 1, -1, -1):  # L^T x = z
        for p in range(i + 1, m):
            l_pi = matrix[p, i]
            for c in range(columns):
                rhs[i, c] -= l_pi * rhs[p, c]


@numba.njit(cache=True)
def _transition(n, k, transition, hold, ramp, B_now, B_next, F, L):
    """Transition F (m x m) and force-noise loading L (m x k) of one step (see kalman_pass)."""
    m = 2 * n + k
    for i in range(m):
        for j in range(m):
            F[i, j] = 0.0
        for j in range(k):
            L[i, j] = 0.0
    for j in range(n):
        F[j, j] = transition[j, 0, 0]
        F[j, n + j] = transition[j, 0, 1]
        F[n + j, j] = transition[j, 1, 0]
        F[n + j, n + j] = transition[j, 1, 1]
        for a in range(k):
            F[j, 2 * n + a] = (hold[j, 0] - ramp[j, 0]) * B_now[j, a] + ramp[j, 0] * B_next[j, a]
            F[n + j, 2 * n + a] = (hold[j, 1] - ramp[j, 1]) * B_now[j, a] \
                + ramp[j, 1] * B_next[j, a]
            L[j, a] = ramp[j, 0] * B_next[j, a]
            L[n + j, a] = ramp[j, 1] * B_next[j, a]
    for a in range(k):
        F[2 * n + a, 2 * n + a] = 1.0
        L[2 * n + a, a] = 1.0


# inlined at numba's IR level into the filter: the block's numbers stay in registers
@numba.njit(cache=True, inline="always")
def _congruence(b00, b01, b10, b11, c00, c01, c10, c11, x00, x01, x10, x11):
    """The 2 x 2 block B X C^T of A P A^T for the modes' blocks B = A_i and C = A_j and P's
    block X between them, written out (returned as z00, z01, z10, z11)."""
    y00 = b00 * x00 + b01 * x10
    y01 = b00 * x01 + b01 * x11
    y10 = b10 * x00 + b11 * x10
    y11 = b10 * x01 + b11 * x11
    return (y00 * c00 + y01 * c01, y00 * c10 + y01 * c11,
            y10 * c00 + y11 * c01, y10 * c10 + y11 * c11)


# The sizes are run-time values (the arrays' shapes), so one compilation serves every number
# of modes and axles. Compiled per (n, k) instead (the sizes as tuple lengths, loops of fixed
# trip counts that LLVM unrolls) a likelihood pass at 3 modes and 2 axles takes 0.9x the
# time of this one, but every new pair compiled again (about 6 s, its memory in the caller's
# peak), and a traffic record's windows meet every total axle count from 2 to 30. So the
# sizes are written out where the model fixes them - a mode's 2 x 2 block - and the loops
# left are over modes, axles and channels; a step with no axle on the span has a prediction
# of its own (one loop nest for both, the drive's terms behind a flag, was 1.3x slower).
# One compiled loop over the time steps, longer than the ~80 lines a function keeps to: the
# block prediction and the channel updates share their work arrays, and a call per step
# passing them (reference counts taken and dropped on each) cost about twice the step.
@numba.njit(cache=True, fastmath=REASSOCIATE)
def _filter(transition, hold, ramp, influence, observation, force_rows, values, variances,
            force_noise, force_correlation, x0, p0, smooth):
    """The forward pass of :func:`kalman_pass`: its log-likelihood, and with ``smooth`` the
    filtered means (T, m), covariances (T, m, m) and predicted covariances (T, m, m) for the
    backward sweep (else arrays of one step).

    The prediction runs by blocks, never forming F: with the state (modal m, forces f),
    F = [[A, G], [0, I]] (A the modes' 2 x 2 blocks a00..a11 per mode, G the forces' drive
    from hold - ramp (h0, h1) and ramp (r0, r1) per mode) and L = [[Lm], [I]]:
    V = A P_mf, U = V + G P_ff (the new P_mf before the noise), P_mm = A P_mm A^T + U G^T
    + G V^T + Lm qC Lm^T, P_mf = U + Lm qC, P_ff = P_ff + qC. P_mm is updated in place by
    the 2 x 2 blocks of a pair of modes (i <= j), written out and mirrored, so P stays
    exactly symmetric. G, Lm, Lm qC, V and U are held transposed (k x 2n), rows along the
    state. A step with no axle on the span at either end (B zero at t - 1 and t) has G = 0
    and Lm = 0 and runs a prediction of its own without them.

    The channels are updated one at a time (no inverse): w = P h skips the row's zero
    entries (gauges see no velocity, forces off the span have no direct term; only exact
    zeros are left out), and P -= g g^T with g = w / sqrt(S) is done in the same sweep over
    P's rows as the next channel's P h.
    """
    steps, n, k = influence.shape
    s = 2 * n
    f = s
    m = s + k
    channels = values.shape[1]
    store = steps if smooth else 1
    x_filtered = np.empty((store, m))
    p_filtered = np.empty((store, m, m))
    p_predicted = np.empty((store, m, m))
    x = np.empty(m)
    P = np.empty((m, m))
    for i in range(m):
        x[i] = x0[i]
        for j in range(m):
            P[i, j] = p0[i, j]
    w = np.empty(m)  # P h of the channel being updated, then its scaled gain
    u = np.empty(m)  # P h of the next one
    H = np.empty((channels, m))  # the step's observed rows, their values and variances
    E = np.empty(channels)
    R = np.empty(channels)
    Gt = np.empty((k, s))
    Lt = np.empty((k, s))
    LC = np.empty((k, s))
    Vt = np.empty((k, s))
    Ut = np.empty((k, s))
    qC = np.empty((k, k))
    for a in range(k):
        for b in range(k):
            qC[a, b] = force_noise * force_correlation[a, b]
    a00 = np.empty(n)
    a01 = np.empty(n)
    a10 = np.empty(n)
    a11 = np.empty(n)
    h0 = np.empty(n)
    h1 = np.empty(n)
    r0 = np.empty(n)
    r1 = np.empty(n)
    for j in range(n):
        a00[j], a01[j] = transition[j, 0, 0], transition[j, 0, 1]
        a10[j], a11[j] = transition[j, 1, 0], transition[j, 1, 1]
        h0[j], h1[j] = hold[j, 0] - ramp[j, 0], hold[j, 1] - ramp[j, 1]
        r0[j], r1[j] = ramp[j, 0], ramp[j, 1]
    driven = np.zeros(steps, dtype=np.bool_)  # an axle on the span: B(t) not all zero
    for t in range(steps):
        for j in range(n):
            for a in range(k):
                if influence[t, j, a] != 0.0:
                    driven[t] = True
    loglik = 0.0
    # the log-determinant part as a running product of the innovation variances, its log
    # taken when it leaves [1e-150, 1e150] and at the end: one log per many steps, not one
    # per channel and step
    product = 1.0
    for t in range(steps):
        if t > 0:  # predict from t-1
            # no axle on the span at either end of the step: G = 0 and Lm = 0, so the forces
            # neither drive the modes nor load their noise (the terms skipped are exact zeros)
            drive = driven[t - 1] or driven[t]
            if not drive:
                for i in range(n):
                    di, vi = i, n + i
                    b00, b01, b10, b11 = a00[i], a01[i], a10[i], a11[i]
                    x_d, x_v = x[di], x[vi]
                    x[di] = b00 * x_d + b01 * x_v
                    x[vi] = b10 * x_d + b11 * x_v
                    for b in range(k):  # P_mf = A P_mf
                        p_d, p_v = P[di, f + b], P[vi, f + b]
                        new_d = b00 * p_d + b01 * p_v
                        new_v = b10 * p_d + b11 * p_v
                        P[di, f + b] = new_d
                        P[f + b, di] = new_d
                        P[vi, f + b] = new_v
                        P[f + b, vi] = new_v
                    for j in range(i, n):  # P_mm = A P_mm A^T by blocks
                        dj, vj = j, n + j
                        c00, c01, c10, c11 = a00[j], a01[j], a10[j], a11[j]
                        z00, z01, z10, z11 = _congruence(
                            b00, b01, b10, b11, c00, c01, c10, c11,
                            P[di, dj], P[di, vj], P[vi, dj], P[vi, vj])
                        P[di, dj] = z00
                        P[dj, di] = z00
                        P[vi, vj] = z11
                        P[vj, vi] = z11
                        P[vi, dj] = z10
                        P[dj, vi] = z10
                        P[di, vj] = z01
                        P[vj, di] = z01
                for a in range(k):
                    for b in range(k):
                        P[f + a, f + b] += qC[a, b]
            else:
                for a in range(k):  # Gt, Lt: F's force columns and L's modal rows
                    for j in range(n):
                        b_now, b_next = influence[t - 1, j, a], influence[t, j, a]
                        Gt[a, j] = h0[j] * b_now + r0[j] * b_next
                        Gt[a, n + j] = h1[j] * b_now + r1[j] * b_next
                        Lt[a, j] = r0[j] * b_next
                        Lt[a, n + j] = r1[j] * b_next
                for b in range(k):  # LC = qC Lt, the transposed Lm qC
                    for i in range(s):
                        total = 0.0
                        for a in range(k):
                            total += qC[b, a] * Lt[a, i]
                        LC[b, i] = total
                for j in range(n):  # the mean, and Vt = (A P_mf)^T
                    d, v = j, n + j
                    x_d, x_v = x[d], x[v]
                    new_d = a00[j] * x_d + a01[j] * x_v
                    new_v = a10[j] * x_d + a11[j] * x_v
                    for b in range(k):
                        new_d += Gt[b, d] * x[f + b]
                        new_v += Gt[b, v] * x[f + b]
                    x[d], x[v] = new_d, new_v
                    for b in range(k):
                        p_d, p_v = P[d, f + b], P[v, f + b]
                        Vt[b, d] = a00[j] * p_d + a01[j] * p_v
                        Vt[b, v] = a10[j] * p_d + a11[j] * p_v
                for b in range(k):  # Ut = Vt + P_ff Gt
                    for i in range(s):
                        total = Vt[b, i]
                        for a in range(k):
                            total += P[f + b, f + a] * Gt[a, i]
                        Ut[b, i] = total
                for i in range(n):  # P_mm by the 2 x 2 blocks of modes (i, j), j >= i
                    di, vi = i, n + i
                    b00, b01, b10, b11 = a00[i], a01[i], a10[i], a11[i]
                    for j in range(i, n):
                        dj, vj = j, n + j
                        c00, c01, c10, c11 = a00[j], a01[j], a10[j], a11[j]
                        z00, z01, z10, z11 = _congruence(
                            b00, b01, b10, b11, c00, c01, c10, c11,
                            P[di, dj], P[di, vj], P[vi, dj], P[vi, vj])
                        for b in range(k):  # + U G^T + G V^T + Lm qC Lm^T on the block
                            u_d, u_v = Ut[b, di], Ut[b, vi]
                            g_d, g_v = Gt[b, di], Gt[b, vi]
                            l_d, l_v = LC[b, di], LC[b, vi]
                            G_d, G_v = Gt[b, dj], Gt[b, vj]
                            V_d, V_v = Vt[b, dj], Vt[b, vj]
                            L_d, L_v = Lt[b, dj], Lt[b, vj]
                            z00 += u_d * G_d + g_d * V_d + l_d * L_d
                            z01 += u_d * G_v + g_d * V_v + l_d * L_v
                            z10 += u_v * G_d + g_v * V_d + l_v * L_d
                            z11 += u_v * G_v + g_v * V_v + l_v * L_v
                        P[di, dj] = z00
                        P[dj, di] = z00
                        P[vi, vj] = z11
                        P[vj, vi] = z11
                        P[vi, dj] = z10
                        P[dj, vi] = z10
                        P[di, vj] = z01  # last: a diagonal block (i == j) keeps its upper entry
                        P[vj, di] = z01
                for b in range(k):  # P_mf = U + Lm qC
                    for i in range(s):
                        value = Ut[b, i] + LC[b, i]
                        P[i, f + b] = value
                        P[f + b, i] = value
                for a in range(k):
                    for b in range(k):
                        P[f + a, f + b] += qC[a, b]
            if smooth:
                p_predicted[t] = P
        q = 0  # the channels observed at this step, their rows gathered
        for c in range(channels):
            r = variances[t, c]
            value = values[t, c]
            if not np.isfinite(value) or not r > 0:
                continue
            for i in range(s):
                H[q, i] = observation[t, c, i]
            for a in range(k):
                H[q, s + a] = force_rows[t, c, a]
            E[q] = value
            R[q] = r
            q += 1
        if q > 0:  # w = P h of the first, by rows of P (P symmetric)
            started = False
            for j in range(m):
                h_j = H[0, j]
                if h_j == 0.0:  # sparse rows: gauges see no velocity, forces off the span
                    continue  # have no direct term
                if started:
                    for i in range(m):
                        w[i] += P[j, i] * h_j
                else:
                    for i in range(m):
                        w[i] = P[j, i] * h_j
                    started = True
            if not started:
                for i in range(m):
                    w[i] = 0.0
        for a in range(q):  # sequential scalar updates
            innovation = E[a]
            S = R[a]
            for i in range(m):
                innovation -= H[a, i] * x[i]
                S += H[a, i] * w[i]
            loglik -= 0.5 * innovation * innovation / S
            product *= 2 * np.pi * S
            if not 1e-150 < product < 1e150:
                loglik -= 0.5 * np.log(product)
                product = 1.0
            # P -= w w^T / S as g g^T with g = w / sqrt(S): g_i g_j and g_j g_i are the same
            # number, so P stays exactly symmetric
            root = 1.0 / np.sqrt(S)
            scaled = innovation * root
            for i in range(m):
                w[i] *= root
                x[i] += w[i] * scaled
                u[i] = 0.0  # the next channel's P h, zeroed here (not by a call to memset)
            if a + 1 == q:
                for i in range(m):
                    w_i = w[i]
                    for j in range(m):
                        P[i, j] -= w_i * w[j]
                continue
            # the next channel's P h in the same sweep over P's rows
            for i in range(m):
                w_i = w[i]
                h_i = H[a + 1, i]
                if h_i == 0.0:
                    for j in range(m):
                        P[i, j] -= w_i * w[j]
                else:
                    for j in range(m):
                        p_ij = P[i, j] - w_i * w[j]
                        P[i, j] = p_ij
                        u[j] += p_ij * h_i
            for i in range(m):
                w[i] = u[i]
        if smooth:
            x_filtered[t] = x
            p_filtered[t] = P
    loglik -= 0.5 * np.log(product)
    return loglik, x_filtered, p_filtered, p_predicted


# every work array allocated once: numpy's products here allocated per step and went through
# BLAS for 8 x 8 matrices, which made the sweep some thirty times the forward pass
@numba.njit(cache=True, fastmath=REASSOCIATE)
def _smooth(transition, hold, ramp, influence, x_filtered, p_filtered, p_predicted):
    """The Rauch-Tung-Striebel sweep of :func:`kalman_pass` over its filter's stored moments:
    the smoothed means (T, m) and the diagonals of the smoothed covariances (T, m)."""
    steps, n, k = influence.shape
    m = 2 * n + k
    F = np.empty((m, m))
    L = np.empty((m, k))
    gain_t = np.empty((m, m))  # F P_f, then the transposed gain
    factor = np.empty((m, m))
    difference = np.empty((m, m))
    product = np.empty((m, m))
    P_next = np.empty((m, m))
    delta = np.empty(m)
    x_smooth = np.empty((steps, m))
    p_diagonal = np.empty((steps, m))
    for i in range(m):
        x_smooth[steps - 1, i] = x_filtered[steps - 1, i]
        p_diagonal[steps - 1, i] = p_filtered[steps - 1, i, i]
        for j in range(m):
            P_next[i, j] = p_filtered[steps - 1, i, j]
    for t in range(steps - 2, -1, -1):
        _transition(n, k, transition, hold, ramp, influence[t], influence[t + 1], F, L)
        x_f = x_filtered[t]
        P_f = p_filtered[t]
        P_p = p_predicted[t + 1]
        for i in range(m):  # the smoothed mean's correction before the gain, F x_f
            total = 0.0
            for j in range(m):
                total += F[i, j] * x_f[j]
            delta[i] = x_smooth[t + 1, i] - total
        for i in range(m):
            for j in range(m):
                gain_t[i, j] = 0.0
                factor[i, j] = P_p[i, j]
                difference[i, j] = P_next[i, j] - P_p[i, j]
            for p in range(m):
                f_ip = F[i, p]
                if f_ip == 0.0:  # F is sparse (the forces' identity block)
                    continue
                for j in range(m):
                    gain_t[i, j] += f_ip * P_f[p, j]
        # gain C = P_f F^T P_p^-1, from P_p C^T = F P_f; P_p may be singular (a stiff mode's
        # state is a fixed function of the forces), and F P_f lies in its range, so any
        # generalised inverse gives the smoothed moments
        semidefinite_solve(factor, gain_t)
        for i in range(m):  # x_s = x_f + C delta, product = C (P_next - P_p)
            total = x_f[i]
            for p in range(m):
                total += gain_t[p, i] * delta[p]
            x_smooth[t, i] = total
            for j in range(m):
                product[i, j] = 0.0
            for p in range(m):
                c_ip = gain_t[p, i]
                for j in range(m):
                    product[i, j] += c_ip * difference[p, j]
        for i in range(m):  # P_s = P_f + product C^T
            for j in range(m):
                P_next[i, j] = P_f[i, j]
            for p in range(m):
                product_ip = product[i, p]
                for j in range(m):
                    P_next[i, j] += product_ip * gain_t[p, j]
            p_diagonal[t, i] = P_next[i, i]
    return x_smooth, p_diagonal


def kalman_pass(transition, hold, ramp, influence, observation, force_rows, values,
                variances, force_noise, force_correlation, x0, p0, smooth):
    """Kalman filter (and optionally Rauch-Tung-Striebel smoother) for moving forces.

    State ``s = (V_1..V_n, V'_1..V'_n, P_1..P_k)``: modal displacements and velocities of the
    beam and the axle forces, the forces a random walk ``P_{t+1} = P_t + w_t`` with
    ``w_t ~ N(0, force_noise C)``, C = ``force_correlation`` (k, k) (the identity for
    independent axles; axles of a group move together unless the data tell them apart). Mode j
    is discretised exactly for a modal input that is
    linear between samples (``transition`` (n, 2, 2), ``hold``, ``ramp`` (n, 2), see
    :func:`movingforce.model.operator.modal_discretisation`), its input
    ``u_j = sum_a B_ja(t) P_a`` with ``influence`` B (T, n, k).

    Observations: ``values`` (T, l) = ``observation`` (T, l, 2n) . (V, V') +
    ``force_rows`` (T, l, k) . P + noise of variance ``variances`` (T, l) (channels
    independent; processed one at a time; a NaN value or a variance that is not positive
    is skipped); the force rows carry the direct terms (accelerations' B(t) P, the static
    correction). ``x0`` (m,), ``p0`` (m, m): the prior of the state at the first sample.

    Returns the log-likelihood of the innovations and, when ``smooth``, the smoothed means
    (T, m) and the diagonals of the smoothed covariances (T, m); otherwise those are empty.
    The first pass on a machine compiles the filter (and the first smoothing pass the
    smoother) for every size at once; cached after.
    """
    # C-contiguous float64 arrays (no copy of those already so): one signature of each
    # kernel, so the one compilation cached serves every later call
    (transition, hold, ramp, influence, observation, force_rows, values, variances,
     force_correlation, x0, p0) = (np.ascontiguousarray(a, dtype=np.float64) for a in (
        transition, hold, ramp, influence, observation, force_rows, values, variances,
        force_correlation, x0, p0))
    steps, n, k = influence.shape
    m = 2 * n + k
    loglik, x_filtered, p_filtered, p_predicted = _filter(
        transition, hold, ramp, influence, observation, force_rows, values, variances,
        float(force_noise), force_correlation, x0, p0, bool(smooth))
    if not smooth:
        return loglik, np.empty((0, m)), np.empty((0, m))
    return (loglik, *_smooth(transition, hold, ramp, influence, x_filtered, p_filtered,
                             p_predicted))


#: The kernels Python calls, by the work that calls them: the others are compiled into these
#: (or inlined) and have no cache of their own. Each is compiled for one signature (the
#: simulator's and the identification's arrays are C-contiguous float64; kalman_pass makes
#: its so), so a cached version is the one a call loads.
ENTRY_KERNELS = {"simulation": (coupled_newmark_sweep,),
                 "identification": (modal_state_filter, moving_least_squares, _filter, _smooth)}


def compiled(work: str) -> bool:
    """Whether every kernel of ``work`` (a key of :data:`ENTRY_KERNELS`) has a version cached
    on disk for this source, so that its first call loads it instead of compiling."""
    return all(kernel._cache._cache_file._load_index() for kernel in ENTRY_KERNELS[work])
