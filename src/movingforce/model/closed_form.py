"""Exact responses of the beam to constant loads crossing at constant speed.

Each mode j of the beam is a damped oscillator driven by ``2 P / (mu L) sin(j pi c tau / L)``
while a load is on the span (tau = time since it entered) and free afterwards; a load crossing
right to left, at ``x = L - c tau``, drives it by ``sin(j pi (L - c tau) / L) = (-1)^(j+1)
sin(j pi c tau / L)``. Its exact
solution from rest is the damped form given by Fryba (1972); with zero damping the sum over modes
is the paper's eq. 9 (deflection) and eq. 14 (moment), with the exact factor 2 L^3 / (pi^4 EI).
Loads superpose. These are the test oracles of the simulator and a public API in their own right.
"""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError
from .bridge import DERIVATIVE_ORDER, Beam
from .vehicles import AxleLayout


def _sine_beam(beam) -> Beam:
    """The beam, if the exact solutions hold for it (sine modes of one uniform span)."""
    if not isinstance(beam, Beam):
        raise ScenarioError(
            f"closed_form: the exact solutions hold for the sine Beam (one uniform simply "
            f"supported span), not for a {type(beam).__name__}; use simulate()")
    return beam


def _single_mode(omega, zeta, forcing_frequency, amplitude, tau, duration):
    """Displacement, velocity, acceleration of ``x'' + 2 zeta omega x' + omega^2 x = a sin(W t)``.

    Starts from rest at tau = 0, forcing on for 0 <= tau <= duration, free afterwards.
    Arrays broadcast; returns three arrays of tau's shape.
    """
    W = forcing_frequency
    omega_d = omega * np.sqrt(1.0 - zeta**2)
    on = np.clip(tau, 0.0, duration)
    decay = np.exp(-zeta * omega * on)
    cos_d, sin_d = np.cos(omega_d * on), np.sin(omega_d * on)
    detuning = omega**2 - W**2
    denominator = detuning**2 + (2 * zeta * omega * W) ** 2
    if denominator > 1e-12 * omega**4:
        # steady state plus the homogeneous part that starts the oscillator from rest
        xp = amplitude * (detuning * np.sin(W * on) - 2 * zeta * omega * W * np.cos(W * on))
        vp = amplitude * W * (detuning * np.cos(W * on) + 2 * zeta * omega * W * np.sin(W * on))
        xp, vp = xp / denominator, vp / denominator
        c1 = amplitude * 2 * zeta * omega * W / denominator
        c2 = (zeta * omega * c1 - amplitude * W * detuning / denominator) / omega_d
        x = xp + decay * (c1 * cos_d + c2 * sin_d)
        v = vp + decay * ((omega_d * c2 - zeta * omega * c1) * cos_d
                          - (omega_d * c1 + zeta * omega * c2) * sin_d)
    else:  # undamped resonance: the secular solution
        x = amplitude / (2 * omega**2) * (np.sin(omega * on) - omega * on * np.cos(omega * on))
        v = amplitude * on * np.sin(omega * on) / (2 * omega)
    # free vibration after the load has left
    s = np.maximum(tau - duration, 0.0)
    decay = np.exp(-zeta * omega * s)
    cos_d, sin_d = np.cos(omega_d * s), np.sin(omega_d * s)
    after = tau > duration
    x_free = decay * (x * cos_d + (v + zeta * omega * x) / omega_d * sin_d)
    v_free = decay * (v * cos_d - (omega**2 * x + zeta * omega * v) / omega_d * sin_d)
    x = np.where(after, x_free, x)
    v = np.where(after, v_free, v)
    force = np.where((tau >= 0) & (tau <= duration), amplitude * np.sin(W * on), 0.0)
    a = force - 2 * zeta * omega * v - omega**2 * x
    before = tau < 0
    return (np.where(before, 0.0, x), np.where(before, 0.0, v), np.where(before, 0.0, a))


def modal_response(beam: Beam, layout: AxleLayout, axle_loads, time):
    """Exact modal displacement, velocity, acceleration for constant axle loads.

    Parameters
    ----------
    beam : Beam
        The exact sine beam (a :class:`~.finite_elements.FiniteElementBeam` is refused).
    layout : AxleLayout
    axle_loads : array_like, (k,)
        Constant force of each axle, N (downward positive).
    time : array_like, (N,)
        Record times, s.

    Returns
    -------
    tuple of three (N, n) arrays: V (m), dV/dt (m/s), d2V/dt2 (m/s^2).
    """
    beam = _sine_beam(beam)
    if layout.leftward and abs(layout.bridge_length - beam.span) > 1e-9 * beam.span:
        raise ScenarioError(f"closed_form: the layout enters over the right end of a "
                            f"{layout.bridge_length:g} m bridge, the beam is {beam.span:g} m")
    time = np.asarray(time, dtype=float)
    loads = np.broadcast_to(np.asarray(axle_loads, dtype=float), (layout.axles,))
    duration = beam.span / layout.speed
    # right to left, sin(j pi (L - c tau) / L) = (-1)^(j+1) sin(j pi c tau / L) (j from 1)
    signs = (-1.0) ** np.arange(beam.modes) if layout.leftward else np.ones(beam.modes)
    result = [np.zeros((time.size, beam.modes)) for _ in range(3)]
    for entry, load in zip(layout.entry_times(), loads, strict=True):
        tau = time - entry
        for j in range(beam.modes):
            parts = _single_mode(
                beam.angular_frequencies[j],
                beam.damping_ratios[j],
                beam.wavenumbers[j] * layout.speed,
                signs[j] * beam.modal_force_factor * load,
                tau,
                duration,
            )
            for total, part in zip(result, parts, strict=True):
                total[:, j] += part
    return tuple(result)


def response(beam: Beam, layout: AxleLayout, axle_loads, time, positions, quantity,
             static_correction: bool = True, neutral_axis_distance=None):
    """Exact response (N x l) at sensor positions of constant loads crossing the beam.

    ``quantity`` is one of displacement (m), velocity (m/s), acceleration (m/s^2),
    bending_moment (N m, sagging positive) or strain (tension positive; give
    ``neutral_axis_distance``, m below the neutral axis, one or one per position). With
    ``static_correction`` (default, as the simulator and the forward operator) the modes above
    the model's n add their quasi-static response (static_correction.py); without it the
    response is the n-mode series alone.
    """
    modal = modal_response(beam, layout, axle_loads, time)
    matrix = beam.observation_matrix(quantity, positions, neutral_axis_distance)
    out = modal[DERIVATIVE_ORDER[quantity]] @ matrix.T
    if static_correction:
        from .static_correction import residual_static_influence

        time = np.asarray(time, dtype=float)
        loads = np.broadcast_to(np.asarray(axle_loads, dtype=float), (layout.axles,))
        direct = residual_static_influence(beam, quantity, positions,
                                           layout.axle_positions(time), neutral_axis_distance)
        out = out + direct @ loads
    return out


def deflection(beam: Beam, layout: AxleLayout, axle_loads, time, positions,
               static_correction: bool = True):
    """Exact deflection (m, down) at ``positions`` (eq. 9 with damping and free vibration)."""
    return response(beam, layout, axle_loads, time, positions, "displacement",
                    static_correction)


def bending_moment(beam: Beam, layout: AxleLayout, axle_loads, time, positions,
                   static_correction: bool = True):
    """Exact sagging bending moment (N m) at ``positions`` (eq. 14, damped, with free vibration)."""
    return response(beam, layout, axle_loads, time, positions, "bending_moment",
                    static_correction)


def free_vibration(beam: Beam, tau, displacement, velocity):
    """Exact damped free vibration of every mode from a modal state at tau = 0.

    ``displacement``, ``velocity`` (n,): V_j and V_j' at tau = 0; ``tau`` (N,) s, >= 0.
    Returns (V, V', V'') each (N, n).
    """
    n = beam.modes
    x0, v0 = np.asarray(displacement, float), np.asarray(velocity, float)
    return tuple(basis[:, :n] * x0 + basis[:, n:] * v0
                 for basis in unit_free_vibrations(beam, tau))


def unit_free_vibrations(beam: Beam, tau, orders=(0, 1, 2)):
    """Exact damped free vibration of every mode from a unit modal state at tau = 0: each of
    (V, V', V'') is (N, 2n), column j from V_j = 1 and column n + j from V_j' = 1 (the other
    coordinates at rest); ``tau`` (N,) s, >= 0. Only the time-derivative ``orders`` asked for
    are computed, the others are None. The modes are uncoupled, so any initial state is
    these columns combined (:func:`free_vibration`)."""
    tau = np.asarray(tau, dtype=float)[None, :]
    omega, zeta = beam.angular_frequencies[:, None], beam.damping_ratios[:, None]
    omega_d = omega * np.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * omega * tau)
    return _unit_states(beam, decay * np.cos(omega_d * tau), decay * np.sin(omega_d * tau),
                        orders)


def uniform_unit_free_vibrations(beam: Beam, interval: float, count: int, orders=(0, 1, 2)):
    """:func:`unit_free_vibrations` at tau = 0, ``interval``, ... (``count`` samples, s).

    On a uniform grid the damped oscillation exp((-zeta omega + i omega_d) tau) at sample
    b B + r is its value at b B times its value at r (B about sqrt(count)): some
    2 sqrt(count) exponentials and trigonometric values per mode instead of 3 count, equal
    to them within the rounding of their own arguments (omega tau eps)."""
    omega, zeta = beam.angular_frequencies[:, None], beam.damping_ratios[:, None]
    omega_d = omega * np.sqrt(1 - zeta**2)
    block = max(1, int(np.ceil(np.sqrt(count))))
    blocks = -(-count // block)

    def oscillation(tau):  # (n, m) real and imaginary parts of the damped oscillation
        decay = np.exp(-zeta * omega * tau)
        return decay * np.cos(omega_d * tau), decay * np.sin(omega_d * tau)

    coarse_cos, coarse_sin = oscillation(np.arange(blocks)[None, :] * (block * interval))
    fine_cos, fine_sin = oscillation(np.arange(block)[None, :] * interval)
    coarse_cos, coarse_sin = coarse_cos[:, :, None], coarse_sin[:, :, None]
    fine_cos, fine_sin = fine_cos[:, None, :], fine_sin[:, None, :]
    # mode by mode, every sample a contiguous row (n, blocks, block)
    cos_d = (coarse_cos * fine_cos - coarse_sin * fine_sin).reshape(omega.size, -1)
    sin_d = (coarse_sin * fine_cos + coarse_cos * fine_sin).reshape(omega.size, -1)
    return _unit_states(beam, cos_d[:, :count], sin_d[:, :count], orders)


def _unit_states(beam: Beam, cos_d, sin_d, orders):
    """(V, V', V'') of :func:`unit_free_vibrations` from the damped oscillation's parts
    exp(-zeta omega tau) cos(omega_d tau) and ... sin(...) of every mode, (n, N): computed
    mode by mode along rows (2n, N), returned as their (N, 2n) transposed views."""
    n = beam.modes
    omega, zeta = beam.angular_frequencies[:, None], beam.damping_ratios[:, None]
    omega_d = omega * np.sqrt(1 - zeta**2)
    x = v = None
    if 0 in orders or 2 in orders:
        x = np.empty((2 * n, cos_d.shape[1]))
        np.multiply(sin_d, zeta * omega / omega_d, out=x[:n])
        x[:n] += cos_d
        np.divide(sin_d, omega_d, out=x[n:])
    if 1 in orders or 2 in orders:
        v = np.empty((2 * n, cos_d.shape[1]))
        np.multiply(sin_d, -(omega**2 / omega_d), out=v[:n])
        np.multiply(sin_d, -(zeta * omega / omega_d), out=v[n:])
        v[n:] += cos_d
    a = None
    if 2 in orders:
        twice = np.concatenate([omega, omega])
        a = (-2 * np.concatenate([zeta, zeta]) * twice * v - twice**2 * x).T
    return (x.T if 0 in orders else None, v.T if 1 in orders else None, a)


def shear_force(beam: Beam, layout: AxleLayout, axle_loads, time, positions,
                static_correction: bool = True):
    """Exact shear force V = dM/dx (N) at ``positions`` of constant loads crossing the beam.

    The modal series of a shear falls only as 1/j; with ``static_correction`` (default) the
    static influence line (L - a) / L left of a load, -a / L right of it, is exact at any
    number of modes and the modes supply the dynamics.
    """
    return response(beam, layout, axle_loads, time, positions, "shear_force",
                    static_correction)


def support_reaction(beam: Beam, layout: AxleLayout, axle_loads, time, supports=None,
                     static_correction: bool = True):
    """Exact upward support reactions (N) of constant loads crossing the beam.

    ``supports`` are support positions (m; default both ends, 0 and L). Statically
    R(0) = P (L - a) / L and R(L) = P a / L; dynamically the two add up to the loads on the
    span less the deck's inertial and modal damping forces.
    """
    supports = beam.supports_positions if supports is None else supports
    return response(beam, layout, axle_loads, time, supports, "reaction", static_correction)
