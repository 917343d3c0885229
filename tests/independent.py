"""An independent formulation of the paper's two-axle vehicle-bridge system (eqs 15-22).

Written straight from the paper's Appendix A (with the errata of NOTES.md), as a first-order ODE
for scipy's solve_ivp. The simulator assembles the same physics in a different, general way
(any number of axles and vehicles); the tests and the benchmark compare the two.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def two_axle_rhs(beam, speed, half_spacing, mass, inertia, stiffness, damping, gravity):
    """Right-hand side of eq. 22 for the symmetric two-axle vehicle on a smooth road."""
    n = beam.modes
    L, mu = beam.span, beam.mass_per_length
    omega, zeta = beam.angular_frequencies, beam.damping_ratios
    j = np.arange(1, n + 1)
    weight = mass * gravity / 2  # W_1 = W_2

    def shapes(t):
        x = speed * t - np.array([0.0, 2 * half_spacing])
        on = (x >= 0) & (x <= L)
        return np.where(on[:, None], np.sin(np.outer(x, j) * np.pi / L), 0.0)  # S[i, j]

    def rhs(t, state):
        V, Y, Vd, Yd = state[:n], state[n : n + 2], state[n + 2 : 2 * n + 2], state[2 * n + 2 :]
        y, theta = Y
        yd, thetad = Yd
        S = shapes(t)
        deck = S @ V  # deflection under each axle
        deck_rate = S @ Vd
        axle = np.array([y - half_spacing * theta, y + half_spacing * theta])
        axle_rate = np.array([yd - half_spacing * thetad, yd + half_spacing * thetad])
        P = weight + stiffness * (axle - deck) + damping * (axle_rate - deck_rate)  # eq. 20
        Vdd = -2 * zeta * omega * Vd - omega**2 * V + 2 / (mu * L) * (S.T @ P)  # eq. 21
        ydd = -(P.sum() - 2 * weight) / mass  # eqs 15/18
        thetadd = -half_spacing * (P[1] - P[0]) / inertia  # eqs 16/19
        return np.concatenate([Vd, Yd, Vdd, [ydd, thetadd]])

    return rhs


def solve_two_axle(scenario, time, rtol=1e-10, atol=1e-14):
    """Modal displacements (N, n) of the scenario's two-axle rigid vehicle by DOP853."""
    beam = scenario.bridge
    model = scenario.vehicle.model
    half = model.layout.axle_offsets[1] / 2
    rhs = two_axle_rhs(beam, model.layout.speed, half, model.mass, model.pitch_inertia,
                       model.stiffness[0], model.damping[0], model.gravity)
    n = beam.modes
    y0 = np.zeros(2 * n + 4)
    solution = solve_ivp(rhs, (time[0], time[-1]), y0, method="DOP853", t_eval=time,
                         rtol=rtol, atol=atol)
    return solution.y[:n].T, solution
