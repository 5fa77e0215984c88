# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Receivers as bistatic links: validated once, then the velocity from their Doppler.

A receiver configuration is the resolved configuration's receiver (config.Receiver) or a
dict ``{"name", "position_m", "illuminator_m", "carrier_hz", "num_elements",
"array": {"spacing_m", "axis_deg"} or None}``.
"""

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .. import geometry
from . import aoa

# cond(D) above which the velocity is ridge-regularised toward the previous one: the
# bisectors are then nearly parallel and noise is amplified more than 25x
MAX_COND = 25.0


@dataclass
class Link:
    name: str
    rx: np.ndarray
    tx: np.ndarray
    carrier_hz: float
    wavelength: float
    estimator: object = None      # aoa.AoaEstimator or None
    axis_deg: float = 0.0
    # where the measured Doppler belongs: the array centre. The detector combines the elements
    # non-coherently and element m's echo runs m*spacing*(du/dt . axis)/lambda ahead of element
    # 0's (0.1-0.2 Hz for 4 elements at 30 m).
    doppler_rx: np.ndarray = None
    # where the bearings are rays from: the array centre too. A target at range r has a
    # spherical wavefront; the phase slope across the elements, what the ULA's estimator fits,
    # is the direction from the centre: element m's path |p - e_m| = r0 - m d cos(theta0)
    # + (m d sin(theta0))^2 / (2 r0), whose least-squares slope over m = 0..M-1 reads
    # cos(theta0) - (M - 1) d sin^2(theta0) / (2 r0), the cosine seen from the centre. From
    # element 0 a 4-element half-wavelength array's bearing is 1.5 d sin(theta) / r off: 0.12
    # deg at 50 m, six times its noise at 30 dB (recordings with exact path lengths,
    # tests/bench/bearing_errors.py).
    aoa_rx: np.ndarray = None
    # the cos(theta) offset the tracker removed from this array's bearings (fitted from the
    # Doppler: start.fit_bearing_bias); what is left of its bias is that fit's error, not the
    # raw element phases' (fusion.FusionEKF)
    cos_offset_removed: float = 0.0

    def __post_init__(self):
        if self.doppler_rx is None:
            self.doppler_rx = self.rx
        if self.aoa_rx is None:
            self.aoa_rx = self.doppler_rx


def point(v, what):
    """v as a finite 2-vector, or ValueError naming what."""
    try:
        p = np.asarray(v, float).reshape(2)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be [x, y] in metres, got {v!r}") from None
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return p


def _as_dict(r):
    return r.as_dict() if hasattr(r, "as_dict") else r


def make_links(receivers, aoa_method="beamscan", log=None):
    """Validate the receiver configuration; ValueError with a one-line reason. log: the
    grlog.BlockLog the AoA estimators warn through."""
    if receivers is None or len(receivers) < 2:
        raise ValueError(f"need at least 2 receivers, got {0 if receivers is None else len(receivers)}")
    links = []
    for r in map(_as_dict, receivers):
        if not isinstance(r, dict) or "name" not in r:
            raise ValueError(f"receiver must be a dict with a 'name', got {r!r}")
        name = str(r["name"])
        rx = point(r.get("position_m"), f"receiver {name}: position_m")
        tx = point(r.get("illuminator_m"), f"receiver {name}: illuminator_m")
        carrier = float(r.get("carrier_hz", math.nan))
        if not (math.isfinite(carrier) and carrier > 0):
            raise ValueError(f"receiver {name}: carrier_hz must be positive, got {r.get('carrier_hz')!r}")
        if np.linalg.norm(tx - rx) < 1.0:
            raise ValueError(f"receiver {name}: illuminator at the receiver (no bistatic geometry)")
        m = int(r.get("num_elements", 1) or 1)
        arr = r.get("array")
        est, axis = None, 0.0
        centre = rx
        if m >= 2 and arr:
            axis = float(arr.get("axis_deg", 0.0))
            est = aoa.AoaEstimator(m, float(arr["spacing_m"]), axis, carrier, aoa_method, log=log)
            centre = geometry.array_centre(rx, m, float(arr["spacing_m"]), axis)
        links.append(Link(name, rx, tx, carrier, geometry.wavelength_m(carrier), est, axis, centre,
                          centre))
    names = [l.name for l in links]
    if len(set(names)) != len(names):
        raise ValueError(f"receiver names must be unique, got {names}")
    for a, b in itertools.combinations(links, 2):
        if np.linalg.norm(a.rx - b.rx) < 0.1:
            raise ValueError(f"receivers {a.name} and {b.name} are at the same place")
    pts = np.concatenate([[l.rx, l.tx] for l in links])
    c = pts - pts.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    # spread across the best line, metres: below 1 m every bisector pair is symmetric
    if s[1] / math.sqrt(len(pts)) < 1.0:
        raise ValueError("receivers and illuminators are collinear: the two sides of "
                         "that line give the same Doppler")
    return links


def link_tuples(links):
    return [(l.tx, l.doppler_rx, l.wavelength) for l in links]


def velocity_from_doppler(p, f_hz, links, v_prev=None, max_cond=MAX_COND):
    """v with D(p) v = f (least squares for > 2 receivers); (v, cond, flags).

    cond(D) > max_cond (bisectors nearly parallel): ridge-regularised toward
    v_prev (the previous velocity) instead of blowing up; flag ``singular_D``.
    """
    f = np.asarray(f_hz, float)
    v_prev = np.zeros(2) if v_prev is None else np.asarray(v_prev, float)
    try:
        D = geometry.doppler_matrix(np.asarray(p, float), link_tuples(links))
    except ValueError:
        return v_prev.copy(), math.inf, ["at_node"]
    s = np.linalg.svd(D, compute_uv=False)
    cond = s[0] / s[-1] if s[-1] > 0 else math.inf
    if cond <= max_cond:
        return np.linalg.lstsq(D, f, rcond=None)[0], cond, []
    mu = (s[0] / max_cond) ** 2
    v = np.linalg.solve(D.T @ D + mu * np.eye(2), D.T @ f + mu * v_prev)
    return v, cond, ["singular_D"]
