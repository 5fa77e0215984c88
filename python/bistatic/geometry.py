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
    """ULA response to a plane wave from angle_from_axis_deg (0 = along the axis)."""
    m = np.arange(num_elements)
    phase = 2 * np.pi * m * spacing_m * np.cos(np.radians(angle_from_axis_deg)) / wavelength
    return np.exp(1j * phase)
