# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Where the track starts: a known position, or AoA triangulation with the mirror resolved.

A ULA sees only the angle from its axis, so each array allows two bearings (axis +- angle).
Without a known start, the start is triangulated from the AoA of the first seconds; of all
side pairings, the one whose triangulated positions fit the track integrated from the measured
Doppler wins (:func:`resolve_mirror`). A known start tells each array's side directly.
"""

import itertools
from dataclasses import dataclass
import math

import numpy as np

from .. import geometry
from ..calibration import MIN_CORRECTION_DEG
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
    """+1 if p lies counter-clockwise of the array axis seen from the array centre, else -1."""
    c = link.aoa_rx
    return geometry.side_of_axis(math.atan2(p[1] - c[1], p[0] - c[0]), link.axis_deg)


def triangulate_sides(links, theta_deg, sides):
    """Triangulate one hop: theta (deg from each array axis) and a side (+1/-1) each."""
    use = [i for i, l in enumerate(links) if l.estimator is not None and math.isfinite(theta_deg[i])]
    if len(use) < 2:
        return None
    b = [links[i].axis_deg + sides[i] * theta_deg[i] for i in use]
    return aoa.triangulate([links[i].aoa_rx for i in use], b)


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


def resolve_mirror(links, times_s, theta_deg, doppler_hz, max_cond=MAX_COND, sides=None):
    """Pick the side of every array and the start from AoA + Doppler together.

    For every pairing of sides, the hops are triangulated; the track integrated
    from the measured Doppler is fitted to those positions (its start moved by
    the median residual, three times); the pairing with the smallest median
    residual wins; sides (one per link) given: only that pairing. Returns (sides, start
    position at times_s[0], score_m, {sides: score}) or raises ValueError if no pairing
    triangulates.
    """
    t = np.asarray(times_s, float)
    th = np.asarray(theta_deg, float).reshape(len(t), len(links))
    F = np.asarray(doppler_hz, float).reshape(len(t), len(links))
    arrays = [i for i, l in enumerate(links) if l.estimator is not None]
    scores = {}
    best = None
    combos = (itertools.product((1, -1), repeat=len(arrays)) if sides is None
              else [tuple(sides[i] for i in arrays)])
    for combo in combos:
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
        d = np.asarray(p, float) - l.aoa_rx
        r = float(np.linalg.norm(d))
        if r < 1e-3:
            continue
        n = np.array([-d[1], d[0]]) / r
        th = float(aoa.true_angle_from_axis_deg(p, l.aoa_rx, l.axis_deg))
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
    expected = float(aoa.true_angle_from_axis_deg(p_init, link.aoa_rx, link.axis_deg))
    range_m = float(np.linalg.norm(p_init - link.aoa_rx))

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
        err = np.abs(near.aoa_deg - aoa.true_angle_from_axis_deg(p, l.aoa_rx, l.axis_deg))
        inside = np.isfinite(err) & (err <= tolerance_deg)
        if not inside.any():
            return np.zeros(2)
        f.append(near.doppler_hz[int(np.argmax(np.where(inside, near.magnitude, -np.inf)))])
    v0, _, _ = velocity_from_doppler(p, np.array(f), links, None, max_cond)
    if not (np.all(np.isfinite(v0)) and np.linalg.norm(v0) <= max_speed_mps):
        return np.zeros(2)
    return v0


# -- bearing bias of each array, from the Doppler ---------------------------------------------
# A ULA's element phase errors that the calibration leaves (endfire: none removed) shift its
# spatial frequency psi = k d cos(theta) by the errors' least-squares slope across the
# elements: a constant offset c of cos(theta) per array, the same for every target direction.
# Such a bias does not average out over hops and carries the start (and the track) range x
# bias off. It is observable from the Doppler: the triangulated positions, biased, move with
# the right velocity but at the wrong place, where D(p) v differs from the measured Doppler of
# every receiver (at 100 m, 1 deg is 1.7 m, ~0.5 Hz at 5 m/s against the detector's ~0.1 Hz).
BIAS_MAX_COS = 0.08       # |c| searched: 4.6 deg at broadside (20 deg element phase errors)
BIAS_COARSE_STEP = 0.004  # the coarse grid of c (0.23 deg at broadside), then 10x finer
# the bias is taken only when removing it explains at least this fraction of the misfit of the
# triangulated hops to the Doppler track; otherwise the misfit is mostly the Doppler track's
# own error (hover, the notch, integration drift), which a fitted bias would only copy into
# the bearings
BIAS_MIN_EXPLAINED = 0.5
# with a known start the Doppler track is not moved, and its own drift is a misfit too: the
# detector's Doppler error (0.1 Hz, p90 0.1-0.3 Hz on the campaign) is lambda x 0.1 Hz x
# cond(D) of velocity error, on average half the window's length of drift. A misfit below
# that is not taken for a bias.
BIAS_DOPPLER_ERROR_HZ = 0.1


def calibrated_max_cos(link, max_element_deg=MIN_CORRECTION_DEG):
    """The largest cos(theta) offset an array calibrated to within max_element_deg per element
    can keep: its end elements max_element_deg off either way, a slope of
    2 max_element_deg / (M - 1) per element, over k d (0.011 for 4 elements at half a
    wavelength and 3 deg)."""
    e = link.estimator
    slope = math.radians(2.0 * max_element_deg / (e.num_elements - 1))
    return slope / (2 * math.pi * e.spacing_m / e.wavelength)


def correct_angle_deg(theta_deg, cos_offset):
    """The angle from the axis (deg) of an array whose cos(theta) reads cos_offset high."""
    th = np.asarray(theta_deg, float)
    return np.degrees(np.arccos(np.clip(np.cos(np.radians(th)) - cos_offset, -1.0, 1.0)))


def _triangulate_all(links, theta_deg, sides):
    """Every row of theta_deg (N x L, deg from each array axis) triangulated over the arrays
    with a finite angle (aoa.triangulate_rows): positions (N, 2) and the mask of rows that
    cross."""
    arrays = [i for i, l in enumerate(links) if l.estimator is not None]
    bearings = np.stack([links[i].axis_deg + sides[i] * theta_deg[:, i] for i in arrays], axis=1)
    return aoa.triangulate_rows([links[i].aoa_rx for i in arrays], bearings)


def _linearized_track(links, t, F, p0, max_cond, t0=None, dp_m=0.5):
    """The track integrated from the Doppler F from p0 at t0 (t[0] if None), Q0 (N, 2), and
    its Jacobian dQ/dp0 (N, 2, 2) by finite differences of dp_m; t0 given: the start is
    known, the Jacobian 0 (the start does not move)."""
    Q0, _, _ = integrate_doppler(t, F, p0, t[0] if t0 is None else t0, links, max_cond)
    J = np.zeros((len(t), 2, 2))
    if t0 is not None:
        return Q0, J
    for a in range(2):
        d = np.zeros(2)
        d[a] = dp_m
        Q, _, _ = integrate_doppler(t, F, np.asarray(p0, float) + d, t[0], links, max_cond)
        J[:, :, a] = (Q - Q0) / dp_m
    return Q0, J


def _bias_cost(links, th, sides, offsets, Q0, J, block_hops=10):
    """How far the hops triangulated with the arrays' cos(theta) offsets removed are from the
    Doppler track (Q0 + J dp, dp fitted by least squares): the median over blocks of
    block_hops hops of the block-mean residual (m), and the dp."""
    thc = th.copy()
    for i, c in offsets.items():
        thc[:, i] = correct_angle_deg(th[:, i], c)
    pc, ok = _triangulate_all(links, thc, sides)
    if ok.sum() < 20:
        return math.inf, np.zeros(2)
    r = pc[ok] - Q0[ok]
    Jk = J[ok]
    A = np.einsum("kia,kib->ab", Jk, Jk)
    g = np.einsum("kia,ki->a", Jk, r)
    dp = np.linalg.lstsq(A, g, rcond=None)[0]
    e = np.full((len(th), 2), np.nan)
    e[ok] = r - Jk @ dp
    nb = max(1, len(th) // block_hops)
    blocks = [np.nanmean(b, axis=0) for b in np.array_split(e, nb) if np.any(np.isfinite(b[:, 0]))]
    return float(np.median(np.linalg.norm(np.array(blocks), axis=1))), dp


@dataclass
class BearingBias:
    """Per link the fitted cos(theta) offset (0 for a link not fitted), and the misfit
    (start._bias_cost, m) of the triangulated hops to the Doppler track with and without it."""
    cos_offset: list
    misfit_m: float
    misfit_zero_m: float


def fit_bearing_bias(links, times_s, theta_deg, doppler_hz, sides, start_m, free=None,
                     max_cond=MAX_COND, max_cos=BIAS_MAX_COS, coarse_step=BIAS_COARSE_STEP,
                     start_time_s=None):
    """The cos(theta) offset of each array in free (link indices; None: every array) that
    brings the hops triangulated from every array onto the track integrated from the measured
    Doppler (from start_m at times_s[0], moved as fits best; start_time_s given: from the
    known start start_m at start_time_s, not moved). max_cos: the largest offset each array
    can have (one value, or one per link: calibrated_max_cos for a calibrated array). A grid
    over [-max_cos, max_cos] (coarse_step, at most a quarter of the range; jointly for two
    arrays, coordinate-wise for more), then one ten times finer around the best. Returns a
    :class:`BearingBias`: its offsets all 0 when they explain less than BIAS_MIN_EXPLAINED of
    the misfit, or when one sits at the edge of its range (not a bias the array can have:
    the misfit is the Doppler track's own), or (known start) when the misfit is below the
    drift the Doppler error gives (BIAS_DOPPLER_ERROR_HZ); None when nothing is to be fitted,
    fewer than two arrays triangulate, too few hops cross or fewer than two steps have every
    receiver's Doppler."""
    t = np.asarray(times_s, float)
    th = np.asarray(theta_deg, float).reshape(len(t), len(links))
    F = np.asarray(doppler_hz, float).reshape(len(t), len(links))
    # the Doppler track is integrated over the steps every receiver has a Doppler for (a
    # receiver whose recording starts late has none before its first hop)
    have = np.all(np.isfinite(F), axis=1)
    t, th, F = t[have], th[have], F[have]
    if len(t) < 2:
        return None
    arrays = [i for i, l in enumerate(links) if l.estimator is not None]
    free = [i for i in (arrays if free is None else free) if i in arrays]
    if len(arrays) < 2 or not free:
        return None
    limit = {i: float(max_cos[i] if np.ndim(max_cos) else max_cos) for i in free}
    try:
        Q0, J = _linearized_track(links, t, F, start_m, max_cond, start_time_s)
    except ValueError:
        return None
    zero, _ = _bias_cost(links, th, sides, {}, Q0, J)
    if not math.isfinite(zero):
        return None
    best = {i: 0.0 for i in free}
    best_cost = zero
    step = {i: min(coarse_step, limit[i] / 4) for i in free}
    for fine in (False, True):
        grids = {}
        for i in free:
            h = step[i] if fine else limit[i]
            st = step[i] / 10 if fine else step[i]
            g = best[i] + np.arange(-h, h + st / 2, st)
            grids[i] = g[np.abs(g) <= limit[i] + 1e-12]
        if len(free) <= 2:
            for d in itertools.product(*(grids[i] for i in free)):
                trial = dict(zip(free, d))
                cost, _ = _bias_cost(links, th, sides, trial, Q0, J)
                if cost < best_cost:
                    best_cost, best = cost, trial
        else:
            for _ in range(2):
                for i in free:
                    for c in grids[i]:
                        trial = dict(best)
                        trial[i] = c
                        cost, _ = _bias_cost(links, th, sides, trial, Q0, J)
                        if cost < best_cost:
                            best_cost, best = cost, trial
    at_edge = any(abs(best[i]) >= limit[i] - step[i] / 20 for i in free)
    drift_m = 0.0
    if start_time_s is not None:
        _, cond, _ = velocity_from_doppler(start_m, np.zeros(len(links)), links, None, max_cond)
        lam = max(l.wavelength for l in links)
        drift_m = lam * BIAS_DOPPLER_ERROR_HZ * min(cond, max_cond) * 0.5 * float(np.ptp(t))
    if best_cost > (1.0 - BIAS_MIN_EXPLAINED) * zero or at_edge or zero < drift_m:
        best = {}
    return BearingBias([float(best.get(i, 0.0)) for i in range(len(links))], best_cost, zero)
