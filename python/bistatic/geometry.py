# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Bistatic geometry in the plane, shared by the simulator and the trackers.

Conventions (the paper's): positions in metres, 2-D. The bistatic range of a
target at p for a transmitter t and receiver r is |p - t| + |p - r|; its
Doppler is f = -(1/lambda) d/dt(range) = D v with the row
D = -(1/lambda) (u_t + u_r)^T, u_t, u_r the unit vectors from t and r to p.
A uniform linear array has element m at r + m * spacing * (cos, sin)(axis);
the echo at element m has phase +2 pi (r_m - r) . u / lambda relative to
element 0, u the unit vector from the receiver to the target.
"""

import math

import numpy as np

SPEED_OF_LIGHT_MPS = 299_792_458.0


def wavelength_m(carrier_hz):
    if not np.isfinite(carrier_hz) or carrier_hz <= 0:
        raise ValueError(f"carrier frequency must be positive, got {carrier_hz}")
    return SPEED_OF_LIGHT_MPS / carrier_hz


def direction(angle_deg):
    """Unit vector at angle_deg counter-clockwise from the x axis (an array axis, a heading)."""
    a = math.radians(angle_deg)
    return np.array([math.cos(a), math.sin(a)])


def array_centre(rx, num_elements, spacing_m, axis_deg):
    """Centre of a ULA whose element 0 is at rx: where its non-coherent Doppler belongs."""
    return np.asarray(rx, float) + 0.5 * (num_elements - 1) * spacing_m * direction(axis_deg)


def side_of_axis(bearing_rad, axis_deg):
    """+1 if the bearing lies counter-clockwise of the array axis (the ULA's mirror side
    axis + theta), else -1."""
    a = math.degrees(bearing_rad) - axis_deg
    return 1 if (a + 180.0) % 360.0 - 180.0 >= 0.0 else -1


def _unit(v):
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < 1e-9):
        raise ValueError("target coincides with a transmitter or receiver")
    return v / n


def bistatic_range_m(p, tx, rx):
    """|p - tx| + |p - rx| for one or many positions p (shape (..., 2))."""
    p = np.asarray(p, dtype=float)
    return np.linalg.norm(p - tx, axis=-1) + np.linalg.norm(p - rx, axis=-1)


def doppler_row(p, tx, rx, wavelength):
    """The row of D for one receiver at target position(s) p: shape (..., 2), Hz per m/s."""
    p = np.asarray(p, dtype=float)
    return -(_unit(p - np.asarray(tx, float)) + _unit(p - np.asarray(rx, float))) / wavelength


def doppler_and_gradient(px, py, vx, vy, tx, rx, wavelength):
    """The same row for one target as plain floats, with what an EKF needs: (f, (Dx, Dy),
    (df/dx, df/dy)) for position (px, py) and velocity (vx, vy), or None at a node. Float
    arithmetic because a filter calls it for every detection of every step, where numpy's
    per-call overhead on 2-vectors dominates."""
    ex, ey = px - float(tx[0]), py - float(tx[1])
    sx, sy = px - float(rx[0]), py - float(rx[1])
    rt, rr = math.hypot(ex, ey), math.hypot(sx, sy)
    if rt < 1e-6 or rr < 1e-6:
        return None
    utx, uty, urx, ury = ex / rt, ey / rt, sx / rr, sy / rr
    rowx, rowy = -(utx + urx) / wavelength, -(uty + ury) / wavelength
    ut_v, ur_v = utx * vx + uty * vy, urx * vx + ury * vy
    gx = -((vx - utx * ut_v) / rt + (vx - urx * ur_v) / rr) / wavelength
    gy = -((vy - uty * ut_v) / rt + (vy - ury * ur_v) / rr) / wavelength
    return rowx * vx + rowy * vy, (rowx, rowy), (gx, gy)


def bistatic_doppler_hz(p, v, tx, rx, wavelength):
    """Exact bistatic Doppler of a target at p moving with velocity v."""
    return np.sum(doppler_row(p, tx, rx, wavelength) * np.asarray(v, float), axis=-1)


def doppler_matrix(p, links):
    """D for the links [(tx, rx, wavelength), ...] at position p: shape (len(links), 2)."""
    return np.stack([doppler_row(p, tx, rx, lam) for tx, rx, lam in links])


def angle_of_arrival_deg(p, rx, axis_deg):
    """Angle of the target seen from rx, measured from the array axis, in (-180, 180]."""
    d = np.asarray(p, float) - np.asarray(rx, float)
    return np.degrees(np.arctan2(d[..., 1], d[..., 0])) - axis_deg


def steering_vector(angle_from_axis_deg, num_elements, spacing_m, wavelength):
    """ULA response to a plane wave from angle_from_axis_deg (0 = along the axis): shape (M,)
    for one angle, (len(angles), M) for an array of angles."""
    m = np.arange(num_elements)
    c = np.cos(np.radians(angle_from_axis_deg))
    phase = 2 * np.pi * spacing_m * np.asarray(c)[..., None] * m / wavelength
    return np.exp(1j * phase)
