# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Where the track starts: a known position, or AoA triangulation with the mirror resolved.

A ULA sees only the angle from its axis, so each array allows two bearings (axis +- angle).
Without a known start, the start is triangulated from the AoA of the first seconds; of all
side pairings, the one whose triangulated positions fit the track integrated from the measured
Doppler wins (:func:`resolve_mirror`). A known start tells each array's side directly.
"""

import itertools
import math

import numpy as np

from .. import geometry
from . import aoa
from .integration import integrate_doppler
from .links import MAX_COND, velocity_from_doppler

# a detection "points at" a known start when its AoA is within this of the start's
START_AOA_TOLERANCE_DEG = 10.0
# the largest position sigma a start from AoA is given (m): where the bearings nearly cross
# in parallel the triangulation knows nothing along them, but the start fitted from the
# first seconds is not that wrong (campaign: up to 14 m off), and a Doppler update
# linearized over hundreds of metres throws the EKF away (M4-phase-errors-00: 285 m)
AOA_START_MAX_SIGMA_M = 20.0


def side_of_position(p, link):
    """+1 if p lies counter-clockwise of the array axis seen from the receiver, else -1."""
    return geometry.side_of_axis(math.atan2(p[1] - link.rx[1], p[0] - link.rx[0]), link.axis_deg)


def triangulate_sides(links, theta_deg, sides):
    """Triangulate one hop: theta (deg from each array axis) and a side (+1/-1) each."""
    use = [i for i, l in enumerate(links) if l.estimator is not None and math.isfinite(theta_deg[i])]
    if len(use) < 2:
        return None
    b = [links[i].axis_deg + sides[i] * theta_deg[i] for i in use]
    return aoa.triangulate([links[i].rx for i in use], b)


def _doppler_misfit_hz(links, t, pc, ok, F, window_s=1.5):
    """Median |D(p) v - f| over hops and receivers, v the local slope of the positions pc."""
    idx = np.flatnonzero(ok)
    if len(idx) < 5:
        return math.nan
    res = []
    for k in idx:
        near = idx[np.abs(t[idx] - t[k]) <= window_s / 2]
        if len(near) < 5 or np.ptp(t[near]) < window_s / 3:
            continue
        tt = t[near] - t[k]
        # a line fit: the AoA noise is small against the 1.5 s of motion it spans
        v = np.array([np.polyfit(tt, pc[near, c], 1)[0] for c in (0, 1)])
        for i, l in enumerate(links):
            if math.isfinite(F[k, i]):
                row = geometry.doppler_row(pc[k], l.tx, l.doppler_rx, l.wavelength)
                res.append(abs(float(row @ v) - F[k, i]))
    return float(np.median(res)) if len(res) >= 5 else math.nan


def resolve_mirror(links, times_s, theta_deg, doppler_hz, max_cond=MAX_COND):
    """Pick the side of every array and the start from AoA + Doppler together.

    For every pairing of sides, the hops are triangulated; the track integrated
    from the measured Doppler is fitted to those positions (its start moved by
    the median residual, three times); the pairing with the smallest median
    residual wins. Returns (sides, start position at times_s[0], score_m,
    {sides: score}) or raises ValueError if no pairing triangulates.
    """
    t = np.asarray(times_s, float)
    th = np.asarray(theta_deg, float).reshape(len(t), len(links))
    F = np.asarray(doppler_hz, float).reshape(len(t), len(links))
    arrays = [i for i, l in enumerate(links) if l.estimator is not None]
    scores = {}
    best = None
    for combo in itertools.product((1, -1), repeat=len(arrays)):
        sides = [1] * len(links)
        for i, s in zip(arrays, combo):
            sides[i] = s
        pos = [triangulate_sides(links, th[k], sides) for k in range(len(t))]
        ok = np.array([p is not None for p in pos])
        # real arrays miss hops (Doppler in the canceller's notch, fades): a few are enough
        if ok.sum() < max(3, 0.05 * len(t)):
            continue
        pc = np.array([p if p is not None else (np.nan, np.nan) for p in pos])
        start = np.nanmedian(pc[ok][:max(3, ok.sum() // 5)], axis=0)
        for _ in range(4):
            try:
                Q, _, _ = integrate_doppler(t, F, start, t[0], links, max_cond)
            except ValueError:
                break
            res = pc[ok] - Q[ok]
            start = start + np.median(res, axis=0)
        Q, _, _ = integrate_doppler(t, F, start, t[0], links, max_cond)
        # residual averaged over blocks of 10 hops: the AoA noise averages out,
        # a track that does not fit the Doppler does not
        res = np.where(ok[:, None], pc - Q, np.nan)
        nb = max(1, len(t) // 10)
        blocks = [np.nanmean(b, axis=0) for b in np.array_split(res, nb)
                  if np.any(np.isfinite(b[:, 0]))]
        err = np.linalg.norm(np.array(blocks), axis=1)
        # unresolved hops count against a pairing: mirrored rays often miss
        fit_m = float(np.median(err)) / max(ok.mean(), 1e-3)
        # the decisive test: the velocity of the triangulated positions must also explain the
        # measured Doppler of every receiver; a mirrored track moves the wrong way for them
        dop = _doppler_misfit_hz(links, t, pc, ok, F)
        score = dop if math.isfinite(dop) else fit_m
        scores[tuple(combo)] = score
        if best is None or score < best[2]:
            best = (sides, start, score)
    if best is None:
        raise ValueError("AoA: no pairing of array sides triangulates the first hops")
    return best[0], best[1], best[2], scores


def aoa_start_covariance(links, p, sides_sigma_deg, floor_sigma_m, max_sigma_m):
    """Position covariance (2 x 2) of a start triangulated from the arrays' bearings at p:
    each array knows p across its bearing to range x sigma (the bearing's sigma grown as
    1/sin(theta) toward endfire, as the fusion EKF's), nothing along it; the arrays'
    information adds. sides_sigma_deg: per link the bearing sigma (deg; None or NaN for a
    link without an array). A start from AoA is that uncertain (at 50-80 m and 4 deg, 4-12 m
    along the weaker axis), however many hops the start was fitted on: the bearings' errors
    of uncalibrated arrays are biases, not noise that averages out. floor_sigma_m: added on
    the diagonal; max_sigma_m: the largest sigma along any axis (AOA_START_MAX_SIGMA_M)."""
    A = np.zeros((2, 2))
    for l, sig in zip(links, sides_sigma_deg):
        if l.estimator is None or sig is None or not math.isfinite(sig):
            continue
        d = np.asarray(p, float) - l.rx
        r = float(np.linalg.norm(d))
        if r < 1e-3:
            continue
        n = np.array([-d[1], d[0]]) / r
        th = float(aoa.true_angle_from_axis_deg(p, l.rx, l.axis_deg))
        s = r * math.radians(sig) / max(math.sin(math.radians(th)), 0.25)
        A += np.outer(n, n) / s ** 2
    floor = float(floor_sigma_m) ** 2
    cap = float(max_sigma_m) ** 2
    w, V = np.linalg.eigh(A)
    # nearly parallel bearings know nothing along them: that axis gets the cap
    var = 1.0 / np.maximum(w, 1.0 / cap) + floor
    return (V * var) @ V.T


def start_check(link, p_init, t_init, start_speed_mps, tolerance_deg=START_AOA_TOLERANCE_DEG):
    """With a known start and an array: a ``f(time_s, snapshot) -> bool`` that accepts only a
    detection whose AoA is the start's, widened by how far the drone can have flown since
    (other movers, a walker or a car, are often stronger than the drone); None otherwise."""
    if p_init is None or link.estimator is None:
        return None
    expected = float(aoa.true_angle_from_axis_deg(p_init, link.rx, link.axis_deg))
    range_m = float(np.linalg.norm(p_init - link.rx))

    def check(t, snapshot):
        th = link.estimator.estimate(snapshot)
        moved = math.degrees(start_speed_mps * max(0.0, t - t_init) / range_m)
        return math.isfinite(th) and abs(th - expected) <= tolerance_deg + moved
    return check


def velocity_from_aoa_match(p, samples, links, max_cond, max_speed_mps,
                            tolerance_deg=START_AOA_TOLERANCE_DEG):
    """v0 from each receiver's strongest detection whose AoA points at p (the echo's LTE
    ghosts share its AoA but are 20 dB weaker); 0 if a receiver has none or the velocity is
    implausible. samples: records.Sample per link."""
    f = []
    for l, s in zip(links, samples):
        near = s.nearby
        err = np.abs(near.aoa_deg - aoa.true_angle_from_axis_deg(p, l.rx, l.axis_deg))
        inside = np.isfinite(err) & (err <= tolerance_deg)
        if not inside.any():
            return np.zeros(2)
        f.append(near.doppler_hz[int(np.argmax(np.where(inside, near.magnitude, -np.inf)))])
    v0, _, _ = velocity_from_doppler(p, np.array(f), links, None, max_cond)
    if not (np.all(np.isfinite(v0)) and np.linalg.norm(v0) <= max_speed_mps):
        return np.zeros(2)
    return v0
