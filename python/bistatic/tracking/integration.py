# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Position from Doppler: v_k = D(p_k)^-1 f_k integrated from a start.

The trapezoid rule between window centres is second order; ``integration="euler"`` is the
paper's literal p_{k+1} = p_k + v_k T_d, which leaves T_d/2 * (velocity change) behind.
"""

import numpy as np

from .links import MAX_COND, velocity_from_doppler

INTEGRATIONS = ("trapezoid", "euler")


def step(p, v, dt, f_hz, links, max_cond=MAX_COND, integration="trapezoid"):
    """One integration step from position p with velocity v (None: none yet) over dt to the
    Doppler f_hz; returns (position, velocity, flags) at the end of the step."""
    if integration == "euler" and v is not None:
        pk = p + v * dt
        vk, _, fl = velocity_from_doppler(pk, f_hz, links, v, max_cond)
        return pk, vk, fl
    guess = p + (v if v is not None else np.zeros(2)) * dt
    for _ in range(3):      # fixed point: v at the new position
        vk, _, fl = velocity_from_doppler(guess, f_hz, links, v, max_cond)
        guess = p + dt * (vk if v is None else 0.5 * (v + vk))
    return guess, vk, fl


def integrate_doppler(times_s, doppler_hz, p0, t0, links, max_cond=MAX_COND,
                      integration="trapezoid"):
    """Positions and velocities at times_s from the Doppler matrix (N x receivers).

    p0 is the position at t0 (<= times_s[0]); the first velocity is held over
    [t0, times_s[0]]. Returns (P, V, flags list).
    """
    t = np.asarray(times_s, float)
    F = np.asarray(doppler_hz, float).reshape(len(t), len(links))
    P = np.zeros((len(t), 2))
    V = np.zeros((len(t), 2))
    flags = [[] for _ in t]
    base, vb, tb = np.asarray(p0, float), None, float(t0)
    for k in range(len(t)):
        P[k], V[k], flags[k] = step(base, vb, t[k] - tb, F[k], links, max_cond, integration)
        base, vb, tb = P[k], V[k], t[k]
    return P, V, flags
