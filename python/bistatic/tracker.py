# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Multi-receiver trackers: detections of every receiver in, track rows out.

Methods (docs/tracking.md explains the choices):

* ``paper``: per receiver gap-filling (gapfill.py) and Kalman smoothing
  (doppler_kalman.py), then v_k = D_k^-1 f_k (least squares for more than two
  receivers) integrated from the start, the time of each velocity being its
  CAF window centre. The integration is the trapezoid rule between window
  centres (second order; ``integration="euler"`` is the paper's literal
  p_{k+1} = p_k + v_k T_d, which leaves T_d/2 * (velocity change) behind).
* ``baseline``: the same integration of the highest CAF peak of each hop
  (``baseline_doppler_hz``), no gap-filling, no Kalman.
* ``aoa``: triangulation of the receivers' AoA at every hop (paper's
  comparison method).
* ``fusion``: EKF on [x, y, vx, vy] (constant velocity, white acceleration)
  with every receiver's gap-filled Doppler and every AoA as measurements,
  Huber-weighted and gated innovations, RTS-smoothed (whole record offline,
  fixed lag online), so that a wrong start converges.

Without a known start, the start is triangulated from the AoA of the first
``aoa_window_s`` seconds; the ULA mirror ambiguity (each receiver sees axis +-
angle) is resolved by keeping, of all side pairings, the one whose
triangulated positions fit the track integrated from the measured Doppler
(:func:`resolve_mirror`).

Receivers are dicts ``{"name", "position_m", "illuminator_m", "carrier_hz",
"num_elements", "array": {"spacing_m", "axis_deg"} or None}``.
"""

import bisect
import dataclasses
import itertools
import logging
import math
import threading
from dataclasses import dataclass

import numpy as np
import pmt
from gnuradio import gr

from . import aoa, detection, doppler_kalman, gapfill, geometry
from .track_sink import TrackRow, drain_stopped_sinks, rows_to_pmt

log = logging.getLogger(__name__)

METHODS = ("fusion", "paper", "baseline", "aoa")
# stream times beyond this are device time (rx_time: Unix or GPS seconds), not a count from
# the stream's first sample: ~11.6 days, longer than any recording, far below any epoch time
DEVICE_TIME_MIN_S = 1e6


# -- receivers and geometry checks ------------------------------------------------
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
    # 0's (0.1-0.2 Hz for 4 elements at 30 m). Bearings stay rays from element 0 (rx), the
    # phase reference of the plane-wave model.
    doppler_rx: np.ndarray = None

    def __post_init__(self):
        if self.doppler_rx is None:
            self.doppler_rx = self.rx


def _point(v, what):
    try:
        p = np.asarray(v, float).reshape(2)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be [x, y] in metres, got {v!r}") from None
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return p


def make_links(receivers, aoa_method="beamscan"):
    """Validate the receiver configuration; ValueError with a one-line reason."""
    if receivers is None or len(receivers) < 2:
        raise ValueError(f"need at least 2 receivers, got {0 if receivers is None else len(receivers)}")
    links = []
    for r in receivers:
        if not isinstance(r, dict) or "name" not in r:
            raise ValueError(f"receiver must be a dict with a 'name', got {r!r}")
        name = str(r["name"])
        rx = _point(r.get("position_m"), f"receiver {name}: position_m")
        tx = _point(r.get("illuminator_m"), f"receiver {name}: illuminator_m")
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
            est = aoa.AoaEstimator(m, float(arr["spacing_m"]), axis, carrier, aoa_method)
            centre = rx + 0.5 * (m - 1) * float(arr["spacing_m"]) * geometry.direction(axis)
        links.append(Link(name, rx, tx, carrier, geometry.wavelength_m(carrier), est, axis, centre))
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


def velocity_from_doppler(p, f_hz, links, v_prev=None, max_cond=25.0):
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


def integrate_doppler(times_s, doppler_hz, p0, t0, links, max_cond=25.0,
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
        dt = t[k] - tb
        if integration == "euler" and vb is not None:
            pk = base + vb * dt
            vk, _, fl = velocity_from_doppler(pk, F[k], links, vb, max_cond)
        else:
            guess = base + (vb if vb is not None else np.zeros(2)) * dt
            for _ in range(3):      # fixed point: v at the new position
                vk, _, fl = velocity_from_doppler(guess, F[k], links, vb, max_cond)
                guess = base + dt * (vk if vb is None else 0.5 * (vb + vk))
            pk = guess
        P[k], V[k], flags[k] = pk, vk, fl
        base, vb, tb = pk, vk, t[k]
    return P, V, flags


# -- mirror ambiguity and the start from AoA --------------------------------------
def side_of_position(p, link):
    """+1 if p lies counter-clockwise of the array axis seen from the receiver, else -1."""
    return _side_of_bearing(math.atan2(p[1] - link.rx[1], p[0] - link.rx[0]), link.axis_deg)


def _side_of_bearing(bearing_rad, axis_deg):
    a = math.degrees(bearing_rad) - axis_deg
    return 1 if (a + 180.0) % 360.0 - 180.0 >= 0.0 else -1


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
        # robust to a stray AoA: the median of pairwise slopes would be nicer; a fit is enough here
        v = np.array([np.polyfit(tt, pc[near, c], 1)[0] for c in (0, 1)])
        for i, l in enumerate(links):
            if math.isfinite(F[k, i]):
                row = geometry.doppler_row(pc[k], l.tx, l.doppler_rx, l.wavelength)
                res.append(abs(float(row @ v) - F[k, i]))
    return float(np.median(res)) if len(res) >= 5 else math.nan


def resolve_mirror(links, times_s, theta_deg, doppler_hz, max_cond=25.0):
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


# -- fusion EKF -------------------------------------------------------------------
class FusionEKF:
    """EKF on [x, y, vx, vy], measurements: bistatic Doppler and AoA bearings."""

    def __init__(self, links, sides, accel_mps2=1.0, doppler_sigma_hz=0.5, aoa_sigma_deg=2.0,
                 huber_k=2.0, gate_sigma=6.0, associate_chi2=9.2):
        self.links = links
        self.sides = sides
        self.q = float(accel_mps2) ** 2
        self.r_dop = float(doppler_sigma_hz) ** 2
        self.r_aoa = math.radians(aoa_sigma_deg) ** 2
        self.huber_k = float(huber_k)
        self.gate = float(gate_sigma)
        # joint (Doppler, AoA) distance that a detection must be within to be associated:
        # chi-square, 2 degrees of freedom, 99 %
        self.associate_chi2 = float(associate_chi2)
        self.same_echo_hz = 2.0
        self.hist = []          # per step one array: t, x_pred, P_pred, x_filt, P_filt, F
        self.x = None
        self.P = None
        self.t = None
        self.num_rejected = 0

    def start(self, t, p, p_sigma, v, v_sigma):
        self.x = np.array([p[0], p[1], v[0], v[1]], float)
        self.P = np.diag([p_sigma ** 2] * 2 + [v_sigma ** 2] * 2)
        self.t = float(t)
        self.hist = []

    def _FQ(self, dt):
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        q = self.q
        Q = np.zeros((4, 4))
        Q[:2, :2] = np.eye(2) * q * dt ** 3 / 3
        Q[:2, 2:] = Q[2:, :2] = np.eye(2) * q * dt ** 2 / 2
        Q[2:, 2:] = np.eye(2) * q * dt
        return F, Q

    def _update(self, z, h, H, R, angle=False):
        nu = z - h
        if angle:
            nu = (nu + math.pi) % (2 * math.pi) - math.pi
        S = float(H @ self.P @ H + R)
        zn = abs(nu) / math.sqrt(S)
        if zn > self.gate:
            self.num_rejected += 1
            return False
        if zn > self.huber_k:          # Huber: inflate R for large residuals
            R = R * zn / self.huber_k
            S = float(H @ self.P @ H + R)
        K = self.P @ H / S
        self.x = self.x + K * nu
        self.P = self.P - np.outer(K, H @ self.P)
        self.P = 0.5 * (self.P + self.P.T)
        return True

    # The two models run for every detection of every step: plain float arithmetic on the 2-D
    # vectors (numpy's per-call overhead on 2-element arrays was most of the tracker's time).
    def _doppler_model(self, i, off):
        """(predicted Doppler, H) of receiver i, or None at a degenerate position."""
        l = self.links[i]
        x, y, vx, vy = self.x.tolist()
        px, py = x + vx * off, y + vy * off
        tx, ty = px - float(l.tx[0]), py - float(l.tx[1])
        rx, ry = px - float(l.doppler_rx[0]), py - float(l.doppler_rx[1])
        rt, rr = math.hypot(tx, ty), math.hypot(rx, ry)
        if rt < 1e-6 or rr < 1e-6:
            return None
        utx, uty, urx, ury = tx / rt, ty / rt, rx / rr, ry / rr
        lam = l.wavelength
        rowx, rowy = -(utx + urx) / lam, -(uty + ury) / lam
        ut_v, ur_v = utx * vx + uty * vy, urx * vx + ury * vy
        hpx = -((vx - utx * ut_v) / rt + (vx - urx * ur_v) / rr) / lam
        hpy = -((vy - uty * ut_v) / rt + (vy - ury * ur_v) / rr) / lam
        return rowx * vx + rowy * vy, np.array([hpx, hpy, rowx + hpx * off, rowy + hpy * off])

    def _aoa_model(self, i, theta, off):
        """(measured bearing, predicted bearing, H, R) of receiver i, or None."""
        l = self.links[i]
        x, y, vx, vy = self.x.tolist()
        dx, dy = x + vx * off - float(l.rx[0]), y + vy * off - float(l.rx[1])
        r2 = dx * dx + dy * dy
        if r2 < 1e-6 or not math.isfinite(theta):
            return None
        # the ULA's side is the predicted position's: the track may cross the axis line
        bearing = math.atan2(dy, dx)
        z = math.radians(l.axis_deg + _side_of_bearing(bearing, l.axis_deg) * theta)
        hx, hy = -dy / r2, dx / r2
        # a ULA's angle error grows as 1/sin(theta) toward endfire
        R = self.r_aoa / max(math.sin(math.radians(theta)), 0.25) ** 2
        return z, bearing, np.array([hx, hy, hx * off, hy * off]), R

    def _distance2(self, z, h, H, R, angle=False):
        nu = z - h
        if angle:
            nu = (nu + math.pi) % (2 * math.pi) - math.pi
        return nu * nu / float(H @ self.P @ H + R)

    def _associate(self, i, freqs, thetas, off):
        """Index of the detection nearest the prediction (Doppler and AoA, normalized), or
        None when none is inside the gate."""
        dm = self._doppler_model(i, off)
        if dm is None or not len(freqs):
            return None
        best, best_d2 = None, self.associate_chi2
        for k, (f, th) in enumerate(zip(freqs, thetas)):
            if not math.isfinite(f):
                continue
            d2 = self._distance2(f, dm[0], dm[1], self.r_dop)
            am = self._aoa_model(i, th, off)
            if am is not None:
                d2 += self._distance2(*am, angle=True)
            if d2 < best_d2:
                best, best_d2 = k, d2
        return best

    def step(self, t, meas):
        """Predict to t, update with meas = [("doppler", i, f_hz, weight, dt_offset),
        ("aoa", i, theta_deg, dt_offset), ("detections", i, f_hz_array, theta_deg_array,
        dt_offset, f_hz_at_t, theta_deg_at_t)]; "detections" updates with the detection the
        prediction explains best (with the gap filler's value at t when that is the same echo).
        Returns the flags of the step."""
        dt = max(t - self.t, 0.0)
        F, Q = self._FQ(dt)
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q
        xp, Pp = self.x.copy(), self.P.copy()
        self.t = t
        flags = []
        expanded = []
        for m in meas:
            if m[0] != "detections":
                expanded.append(m)
                continue
            _, i, freqs, thetas, off, f_at_t, theta_at_t = m
            k = self._associate(i, freqs, thetas, off)
            if k is None:
                if len(freqs):
                    flags.append(f"{self.links[i].name}:unassociated")
                continue
            if abs(freqs[k] - f_at_t) <= self.same_echo_hz and math.isfinite(theta_at_t):
                # the gap filler followed the same echo: its value interpolated to t is the
                # better measurement (no offset to bridge with a constant velocity)
                expanded += [("doppler", i, float(f_at_t), 1.0, 0.0), ("aoa", i, float(theta_at_t), 0.0)]
            else:
                expanded += [("doppler", i, float(freqs[k]), 1.0, off),
                             ("aoa", i, float(thetas[k]), off)]
        for m in expanded:
            name = self.links[m[1]].name
            if m[0] == "doppler":
                _, i, f, w, off = m
                dm = self._doppler_model(i, off) if math.isfinite(f) and w > 0 else None
                if dm is not None and not self._update(f, dm[0], dm[1], self.r_dop / w):
                    flags.append(f"{name}:doppler_outlier")
            else:
                _, i, theta, off = m
                am = self._aoa_model(i, theta, off)
                if am is not None and not self._update(*am, angle=True):
                    flags.append(f"{name}:aoa_outlier")
        # one flat array per step (half the memory of six objects: offline keeps every step)
        self.hist.append(np.concatenate(([t], xp, Pp.ravel(), self.x, self.P.ravel(), F.ravel())))
        return flags

    @staticmethod
    def rts(hist):
        """RTS over stored steps; returns smoothed states (len(hist) x 4)."""
        n = len(hist)
        H = np.array(hist)
        xp_all, Pp_all = H[:, 1:5], H[:, 5:21].reshape(n, 4, 4)
        xs, Ps = H[:, 21:25].copy(), H[:, 25:41].reshape(n, 4, 4).copy()
        F_all = H[:, 41:57].reshape(n, 4, 4)
        for k in range(n - 2, -1, -1):
            Fn, xp, Pp = F_all[k + 1], xp_all[k + 1], Pp_all[k + 1]
            C = Ps[k] @ Fn.T @ np.linalg.inv(Pp)
            xs[k] = xs[k] + C @ (xs[k + 1] - xp)
            Ps[k] = Ps[k] + C @ (Ps[k + 1] - Pp) @ C.T
        return xs


# -- the tracker --------------------------------------------------------------------
# a detection "points at" a known start when its AoA is within this of the start's
START_AOA_TOLERANCE_DEG = 10.0


class Tracker:
    """Plain tracker: ``push(Detections) -> [TrackRow]``, ``finish() -> [TrackRow]``.

    offline=True: nothing comes out until every receiver sent "eos" (or finish()
    is called); then all rows, whole-record smoothing. The steps themselves run as
    the hops arrive (paper's only at the end: it smooths the whole record first).
    offline=False: rows come out as soon as every receiver's Doppler covers them,
    delayed by at most latency_hops (gap-fill look-ahead) + lag_hops (fixed-lag
    smoothing) hops, plus aoa_window_s at the start when AoA is needed (start from AoA, or the
    array sides for the aoa and fusion methods). Offline, the sides and the AoA
    start use the first max(aoa_window_s, mirror_window_s) seconds.
    """

    def __init__(self, receivers, method="fusion", initial_position_m=None, hop_s=0.05,
                 offline=True, initial_time_s=0.0, alpha=0.5, gate_hz=4.0,
                 max_rate_hz_per_s=40.0, latency_hops=10, lag_hops=20,
                 doppler_sigma_hz=0.5, doppler_accel_hz_per_s2=100.0,
                 fusion_doppler_sigma_hz=0.5, aoa_sigma_deg=4.0, accel_mps2=3.0,
                 start_sigma_m=1.0, max_cond=25.0, aoa_window_s=3.0, mirror_window_s=8.0,
                 integration="trapezoid", aoa_method="beamscan", max_speed_mps=20.0,
                 start_speed_mps=6.0, window_s=0.5):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if not (hop_s > 0 and math.isfinite(hop_s)):
            raise ValueError(f"hop_s must be positive, got {hop_s}")
        if integration not in ("trapezoid", "euler"):
            raise ValueError(f"integration must be 'trapezoid' or 'euler', got {integration!r}")
        if not (max_cond > 1):
            raise ValueError(f"max_cond must be > 1, got {max_cond}")
        if not (aoa_window_s > 0):
            raise ValueError(f"aoa_window_s must be positive, got {aoa_window_s}")
        if int(lag_hops) < 0:
            raise ValueError(f"lag_hops must be >= 0, got {lag_hops}")
        self.links = make_links(receivers, aoa_method)
        self.names = [l.name for l in self.links]
        self.index = {n: i for i, n in enumerate(self.names)}
        n_arrays = sum(l.estimator is not None for l in self.links)
        self.p_init = None
        if initial_position_m is not None:
            self.p_init = _point(initial_position_m, "initial_position_m")
            for l in self.links:
                if np.linalg.norm(self.p_init - l.rx) < 0.1 or np.linalg.norm(self.p_init - l.tx) < 0.1:
                    raise ValueError(f"initial_position_m is at {l.name}'s receiver or illuminator")
        if (self.p_init is None or method in ("aoa", "fusion")) and n_arrays < 2:
            if method == "fusion" and self.p_init is not None:
                pass            # fusion then runs on Doppler alone
            else:
                raise ValueError(f"method {method!r} without initial_position_m needs AoA: "
                                 f"fewer than 2 receivers have an array")
        self.method = method
        self.hop_s = float(hop_s)
        self.offline = bool(offline)
        self.t_init = float(initial_time_s)
        self.max_cond = float(max_cond)
        # offline there is no latency to save: a longer window separates the pairings better
        self.aoa_window_s = float(max(aoa_window_s, mirror_window_s) if offline else aoa_window_s)
        self.integration = integration
        self.max_speed_mps = float(max_speed_mps)
        self.start_speed_mps = float(start_speed_mps)
        self.start_sigma_m = float(start_sigma_m)
        self.lag = None if offline else int(lag_hops)
        lat = None if offline else int(latency_hops)
        self.fillers = [gapfill.DopplerGapFiller(n, alpha, gate_hz, max_rate_hz_per_s, lat,
                                                 start_check=self._start_check(l))
                        for n, l in zip(self.names, self.links)]
        self.smoothers = [doppler_kalman.DopplerSmoother(doppler_sigma_hz, doppler_accel_hz_per_s2,
                                                         self.lag if self.lag is not None else 0)
                          for _ in self.names]
        self._offline_smooth = (doppler_sigma_hz, doppler_accel_hz_per_s2)
        self.need_aoa = method in ("aoa", "fusion") or self.p_init is None
        self.ekf_args = dict(accel_mps2=accel_mps2, doppler_sigma_hz=fusion_doppler_sigma_hz,
                             aoa_sigma_deg=aoa_sigma_deg)
        self._hops = [[] for _ in self.names]     # finalized per-receiver hops (time order)
        self._times = [[] for _ in self.names]    # their time_s, for bisection
        self._eos = [False] * len(self.names)
        self._baseline_prev = [None] * len(self.names)
        self._grid_t0 = None
        self._next_grid = 0
        self._steps = []         # grid steps not yet used (before the start is known)
        self._started = False
        self._done = False
        self.sides = [1] * len(self.names)
        self.start_m = None
        self.unknown = {}
        self.num_backwards = 0
        self._rows_out = []
        self._state = {}
        # time 0 (see push): the device time of the earliest receiver's first sample
        self.window_s = float(window_s)
        self.time_origin_s = None
        self._bad_time_base = set()
        self._first_seen = set()
        self._before_origin = []

    def _start_check(self, link, tolerance_deg=START_AOA_TOLERANCE_DEG):
        """With a known start and an array: the gap filler starts only on a detection whose
        AoA is the start's, widened by how far the drone can have flown since (other movers,
        a walker or a car, are often stronger than the drone)."""
        if self.p_init is None or link.estimator is None:
            return None
        expected = float(aoa.true_angle_from_axis_deg(self.p_init, link.rx, link.axis_deg))
        range_m = float(np.linalg.norm(self.p_init - link.rx))

        def check(t, snapshot):
            th = link.estimator.estimate(snapshot)
            moved = math.degrees(self.start_speed_mps * max(0.0, t - self.t_init) / range_m)
            return math.isfinite(th) and abs(th - expected) <= tolerance_deg + moved
        return check

    # ---- input --------------------------------------------------------------
    def push(self, det):
        """One detections message (detection.Detections); returns rows ready now.

        Time 0 is the first sample of the earliest receiver. A stream counted from its first
        sample (no rx_time) is already in that time base; a stream in device time (rx_time:
        GPS or Unix seconds, or a recording's core:datetime) is moved to it once every
        receiver has sent its first message: time_origin_s is then that sample's device time
        (0.0 for counted streams), and row time + time_origin_s is absolute time."""
        if self.time_origin_s is not None:
            return self._push(self._to_track_time(det))
        if det.receiver in self.index:
            self._first_seen.add(det.receiver)
        self._before_origin.append(det)
        if len(self._first_seen) < len(self.names):
            return []
        return self._set_origin()

    def _first_sample_s(self, det):
        """A message's stream start in its own time base: the window centre of hop k lies
        (k + 1) hop_s - window_s / 2 after the first sample, less the detector's decimation
        delay (1.8 ms with its defaults), which this estimate leaves in: device-time rows run
        that much behind the first sample's time."""
        return float(det.time_s) - ((int(det.hop_index) + 1) * self.hop_s - 0.5 * self.window_s)

    def _set_origin(self):
        starts = {}
        for d in self._before_origin:
            if d.receiver in self.index and d.receiver not in starts:
                starts[d.receiver] = self._first_sample_s(d)
        origin = min(starts.values()) if starts else 0.0
        # streams counted from their first sample start within a window of 0
        self.time_origin_s = origin if abs(origin) > DEVICE_TIME_MIN_S else 0.0
        self._bad_time_base = set()
        for name, t in starts.items():
            if abs(t - self.time_origin_s) > DEVICE_TIME_MIN_S:
                self._bad_time_base.add(name)
                log.error("tracker: %s starts %.0f s from the other receivers: one stream has "
                          "device time (rx_time) and another not; its detections are ignored",
                          name, t - self.time_origin_s)
        if self.time_origin_s:
            log.info("tracker: time 0 = device time %.6f s (first sample of the earliest "
                     "receiver)", self.time_origin_s)
        pending, self._before_origin = self._before_origin, []
        rows = []
        for d in pending:
            rows += self._push(self._to_track_time(d))
        return rows

    def _to_track_time(self, det):
        if det.receiver in self._bad_time_base:
            return dataclasses.replace(det, receiver=det.receiver + " (time base)")
        if not self.time_origin_s:
            return det
        return dataclasses.replace(det, time_s=float(det.time_s) - self.time_origin_s)

    def _push(self, det):
        i = self.index.get(det.receiver)
        if i is None:
            if det.receiver not in self.unknown:
                log.warning("tracker: detections of unknown receiver %r ignored "
                            "(known: %s)", det.receiver, self.names)
            self.unknown[det.receiver] = self.unknown.get(det.receiver, 0) + 1
            return []
        if self._eos[i] or self._done:
            return []
        if "warmup" in det.flags:  # the CAF window is still filling: not a measurement at all
            return []
        if self.method == "baseline":
            hops = self._baseline_hop(i, det)
        else:
            before = self.fillers[i].num_backwards
            hops = self.fillers[i].push(det)
            self.num_backwards += self.fillers[i].num_backwards - before
            if self.method == "paper" and not self.offline:
                hops = [h2 for h in hops for h2 in self.smoothers[i].push(h)]
        self._add_hops(i, hops)
        if "eos" in det.flags:
            self._end_receiver(i)
        if all(self._eos):
            return self.finish()
        if self.offline and self.method == "paper":
            return []  # its Doppler smoothing needs the whole record first
        # offline too: the grid steps need only final hops, so they run while the detectors
        # work (at the end they were a serial tail of the run); the rows wait for finish()
        self._advance()
        return [] if self.offline else self._take_rows()

    def _baseline_hop(self, i, det):
        if "eos" in det.flags and not det.valid:
            return []
        t = float(det.time_s)
        last = self._hops[i][-1]["time_s"] if self._hops[i] else -math.inf
        if not math.isfinite(t) or t <= last:
            self.num_backwards += 1
            log.warning("tracker: %s time %.6f s not after %.6f s: ignored", det.receiver, t, last)
            return []
        f = float(det.baseline_doppler_hz)
        flags = []
        if not (det.valid and math.isfinite(f)):
            if self._baseline_prev[i] is None:
                return []
            f = self._baseline_prev[i]
            flags.append("baseline_held")
        self._baseline_prev[i] = f
        snap = None
        if det.valid and det.count and det.snapshots.shape[0] == det.count:
            mag = np.nan_to_num(np.asarray(det.magnitude, float), nan=-1.0)
            snap = det.snapshots[int(np.argmax(mag))] if len(mag) == det.count else None
        return [{"receiver": det.receiver, "time_s": t, "hop_index": det.hop_index,
                 "doppler_hz": f, "flags": tuple(flags), "count": det.count,
                 "snapshot": snap, "magnitude": 0.0}]

    def _add_hops(self, i, hops):
        l = self.links[i]
        for h in hops:
            th = math.nan
            if self.need_aoa and l.estimator is not None and h.get("snapshot") is not None \
                    and len(h["snapshot"]) == l.estimator.num_elements:
                th = l.estimator.estimate(h["snapshot"])
            h["aoa_deg"] = th
            # fusion associates detections itself: every detection's Doppler and AoA
            cands = h.get("candidates")
            if self.method == "fusion" and cands is not None:
                fc, snaps, mag = cands
                ok = l.estimator is not None and snaps is not None and len(snaps) == len(fc)
                h["cand"] = (np.asarray(fc, float),
                             np.array([l.estimator.estimate(s) for s in snaps] if ok
                                      else [math.nan] * len(fc), float), np.asarray(mag, float))
            self._hops[i].append(h)
            self._times[i].append(h["time_s"])

    def _end_receiver(self, i):
        self._eos[i] = True
        if self.method == "baseline":
            return
        hops = self.fillers[i].flush()
        if self.method == "paper" and not self.offline:
            hops = [h2 for h in hops for h2 in self.smoothers[i].push(h)] + self.smoothers[i].flush()
        self._add_hops(i, hops)

    @property
    def finished(self):
        """Whether finish() has run (every receiver's eos, or forced)."""
        return self._done

    def finish(self):
        """End of all streams (or forced): resolve and return the remaining rows."""
        if self._done:
            return self._take_rows()
        early = []
        if self.time_origin_s is None:  # a receiver never sent anything
            early = self._set_origin()
            if self._done:  # the held messages ended every receiver
                return early + self._take_rows()
        for i in range(len(self.names)):
            if not self._eos[i]:
                self._end_receiver(i)
        if self.method == "paper" and self.offline:
            self._smooth_offline()
        self._advance(final=True)
        if not self._started and self._steps:
            self._try_start(force=True)
            if self._started:
                self._run_steps()
        self._finalize()
        self._done = True
        return early + self._take_rows()

    def run(self, detections):
        """Convenience: push a list of Detections (any order of receivers), then finish."""
        rows = []
        for d in detections:
            rows += self.push(d)
        return rows + self.finish()

    # ---- grid alignment ----------------------------------------------------------
    def _smooth_offline(self):
        for i, hops in enumerate(self._hops):
            if not hops:
                continue
            f, _ = doppler_kalman.smooth([h["time_s"] for h in hops], [h["doppler_hz"] for h in hops],
                                         [h["flags"] for h in hops], *self._offline_smooth)
            for h, fs in zip(hops, f):
                h["doppler_raw_hz"] = h["doppler_hz"]
                h["doppler_hz"] = float(fs)
                h["flags"] = tuple(h["flags"]) + ("smoothed",)

    def _interp(self, i, t):
        """(doppler, flags, theta, 0.0, candidates) of receiver i at grid time t, or None if
        not covered; candidates: _cand of the hop within half a hop of t, else None."""
        hops = self._hops[i]
        if not hops or hops[-1]["time_s"] < t - 1e-9 or hops[0]["time_s"] > t + 1e-9:
            return None
        times = self._times[i]
        j = bisect.bisect_left(times, t - 1e-9)
        if times[j] <= t + 1e-9:
            h = hops[j]
            return h["doppler_hz"], set(h["flags"]), h["aoa_deg"], 0.0, self._cand(h, t)
        a, b = hops[j - 1], hops[j]
        w = (t - a["time_s"]) / (b["time_s"] - a["time_s"])
        f = (1 - w) * a["doppler_hz"] + w * b["doppler_hz"]
        flags = set(a["flags"]) | set(b["flags"])
        near = a if w < 0.5 else b
        close = abs(near["time_s"] - t) <= 0.5 * self.hop_s
        ta, tb = a["aoa_deg"], b["aoa_deg"]
        if math.isfinite(ta) and math.isfinite(tb) and b["time_s"] - a["time_s"] < 2.5 * self.hop_s:
            th = (1 - w) * ta + w * tb
        else:
            th = near["aoa_deg"] if close else math.nan
        return f, flags, th, 0.0, self._cand(near, t) if close else None

    @staticmethod
    def _cand(h, t):
        """(Doppler array, AoA array, time offset from t, magnitudes) of a hop's detections,
        or None."""
        c = h.get("cand")
        return None if c is None else (c[0], c[1], h["time_s"] - t, c[2])

    def _advance(self, final=False):
        if self._grid_t0 is None:
            if not all(self._hops):
                return
            self._grid_t0 = max(h[0]["time_s"] for h in self._hops)
        while True:
            t = self._grid_t0 + self._next_grid * self.hop_s
            vals = [self._interp(i, t) for i in range(len(self.names))]
            if any(v is None for v in vals):
                break
            self._next_grid += 1
            self._steps.append((t, vals))
            if not final:
                self._prune(t)
            if not self._started:
                self._try_start()
            if self._started:
                self._run_steps()

    def _prune(self, t):
        for hops, times in zip(self._hops, self._times):
            j = 0
            while j + 2 < len(hops) and times[j + 1] <= t - 3 * self.hop_s:
                j += 1
            if j:
                del hops[:j]
                del times[:j]

    # ---- start --------------------------------------------------------------------
    def _try_start(self, force=False):
        if self.p_init is not None:
            # a known start also tells each array's side: no need to resolve the mirror
            self.start_m, self._start_t = self.p_init, self.t_init
            self.sides = [side_of_position(self.p_init, l) for l in self.links]
            self._started = True
            return
        if self._resolve_sides(force):
            self._started = True

    def _resolve_sides(self, force):
        span = self._steps[-1][0] - self._steps[0][0] if self._steps else 0.0
        if span < self.aoa_window_s and not force:
            return False
        t = np.array([s[0] for s in self._steps])
        th = np.array([[v[2] for v in s[1]] for s in self._steps])
        F = np.array([[v[0] for v in s[1]] for s in self._steps])
        try:
            sides, start, score, scores = resolve_mirror(self.links, t, th, F, self.max_cond)
        except ValueError as e:
            if force:
                log.warning("tracker: %s; no track", e)
                self._steps = []
            return False
        self.sides = sides
        self.mirror_scores = scores
        log.info("tracker: array sides %s (scores %s)", sides, scores)
        if self.p_init is None:
            self.start_m, self._start_t = start, float(t[0])
            self._start_from_aoa = True
        return True

    # ---- the methods, step by step ------------------------------------------------------
    def _row_flags(self, vals):
        fl = []
        for n, v in zip(self.names, vals):
            for f in sorted(v[1]):
                if f not in ("single", "smoothed"):
                    fl.append(f"{n}:{f}")
        return fl

    def _run_steps(self):
        steps, self._steps = self._steps, []
        for t, vals in steps:
            self._step(t, vals)

    def _step(self, t, vals):
        st = self._state
        f = np.array([v[0] for v in vals])
        theta = np.array([v[2] for v in vals])
        flags = self._row_flags(vals)
        if not st:
            st.update(p=np.asarray(self.start_m, float), v=None, t=self._start_t, rows=[],
                      first=True, hist_t=[])
            if getattr(self, "_start_from_aoa", False):
                flags.append("start_from_aoa")
        if self.method in ("paper", "baseline"):
            if st["v"] is None:
                # first velocity: held from the start time to the first window centre;
                # corrected below with the acceleration seen at the second step
                P, V, fl = integrate_doppler([t], f[None, :], st["p"], st["t"], self.links,
                                             self.max_cond, self.integration)
                st.update(p0_time=st["t"], held=(t, f, flags + fl[0]))
                st["p"], st["v"], st["t"] = P[0], V[0], t
                return
            P, V, fl = self._integrate_one(t, f)
            if "held" in st:
                t0, f0, fl0 = st.pop("held")
                acc = (V[0] - st["v"]) / (t - t0)
                shift = -0.5 * acc * (t0 - st["p0_time"]) ** 2
                self._emit(t0, st["p"] + shift, st["v"], f0, fl0)
                P[0] = P[0] + shift
            st["p"], st["v"], st["t"] = P[0], V[0], t
            self._emit(t, P[0], V[0], f, flags + fl[0])
        elif self.method == "aoa":
            # each array's side is the last position's: the track may cross an axis line
            sides = self.sides if st["first"] else [side_of_position(st["p"], l) for l in self.links]
            p = triangulate_sides(self.links, theta, sides)
            if p is None:
                p = st["p"]
                flags.append("aoa_failed")
            elif not st["first"] and st.get("aoa_held", 0) < 20 and np.linalg.norm(p - st["p"]) > \
                    self.max_speed_mps * (t - st["t"]) * (1 + st.get("aoa_held", 0)) + 5.0:
                # nearly parallel rays plus noise can cross far away: a drone cannot jump there
                p = st["p"]
                st["aoa_held"] = st.get("aoa_held", 0) + 1
                flags.append("aoa_implausible")
            else:
                st["aoa_held"] = 0
            v = (p - st["p"]) / (t - st["t"]) if t > st["t"] and not st["first"] else np.zeros(2)
            st["p"], st["t"], st["first"] = p, t, False
            self._emit(t, p, v, f, flags)
        else:
            self._fusion_step(t, f, theta, vals, flags)

    def _velocity_from_aoa_match(self, p, vals, tolerance_deg=START_AOA_TOLERANCE_DEG):
        """(v0, sigma) from each receiver's strongest detection whose AoA points at p (the
        echo's LTE ghosts share its AoA but are 20 dB weaker); (0, start speed) if a
        receiver has none or the velocity is implausible."""
        f = []
        for l, v in zip(self.links, vals):
            freqs, thetas, _, mags = v[4]
            err = np.abs(thetas - aoa.true_angle_from_axis_deg(p, l.rx, l.axis_deg))
            inside = np.isfinite(err) & (err <= tolerance_deg)
            if not inside.any():
                return np.zeros(2), self.start_speed_mps
            f.append(freqs[int(np.argmax(np.where(inside, mags, -np.inf)))])
        v0, _, _ = velocity_from_doppler(p, np.array(f), self.links, None, self.max_cond)
        if not (np.all(np.isfinite(v0)) and np.linalg.norm(v0) <= self.max_speed_mps):
            return np.zeros(2), self.start_speed_mps
        return v0, 1.0

    def _integrate_one(self, t, f):
        st = self._state
        dt = t - st["t"]
        if self.integration == "euler":
            pk = st["p"] + st["v"] * dt
            vk, _, fl = velocity_from_doppler(pk, f, self.links, st["v"], self.max_cond)
        else:
            guess = st["p"] + st["v"] * dt
            for _ in range(3):
                vk, _, fl = velocity_from_doppler(guess, f, self.links, st["v"], self.max_cond)
                guess = st["p"] + dt * 0.5 * (st["v"] + vk)
            pk = guess
        return [pk], [vk], [fl]

    def _fusion_step(self, t, f, theta, vals, flags):
        st = self._state
        associate = all(v[4] is not None for v in vals) and \
            all(l.estimator is not None for l in self.links)
        if "ekf" not in st:
            ekf = FusionEKF(self.links, self.sides, **self.ekf_args)
            if associate:
                # the detections whose AoA points at the start give the first velocity; if a
                # receiver has none, the velocity is left open for the first updates to set
                v0, v_sigma = self._velocity_from_aoa_match(st["p"], vals)
            else:
                v0, _, _ = velocity_from_doppler(st["p"], f, self.links, None, self.max_cond)
                v_sigma = 1.0
            ekf.start(st["t"], st["p"], self.start_sigma_m, v0, v_sigma)
            st["ekf"], st["pending"] = ekf, []
        ekf = st["ekf"]
        meas = []
        for i, v in enumerate(vals):
            if associate:
                # all of the hop's detections: the EKF takes the one its prediction explains
                # (a walker's or a car's echo is often stronger than the drone's)
                meas.append(("detections", i) + v[4][:3] + (v[0], v[2]))
                continue
            # a gap-filled Doppler is a guess: the EKF's own motion model bridges misses better
            filled = "interpolated" in v[1] or "extrapolated" in v[1]
            meas.append(("doppler", i, v[0], 0.0 if filled else 1.0, 0.0))
            if self.links[i].estimator is not None:
                meas.append(("aoa", i, v[2], 0.0))
        flags = flags + ekf.step(t, meas)
        st["pending"].append((t, f, flags))
        if self.lag is not None and len(ekf.hist) > self.lag:
            xs = FusionEKF.rts(ekf.hist)
            t0, f0, fl0 = st["pending"].pop(0)
            x = xs[0]
            ekf.hist.pop(0)
            self._emit(t0, x[:2], x[2:], f0, fl0)

    def _finalize(self):
        st = self._state
        if "held" in st:
            t0, f0, fl0 = st.pop("held")
            self._emit(t0, st["p"], st["v"], f0, fl0)
        if self.method == "fusion" and "ekf" in st and st["pending"]:
            ekf = st["ekf"]
            xs = FusionEKF.rts(ekf.hist)
            for (t, f, fl), x in zip(st["pending"], xs[-len(st["pending"]):]):
                self._emit(t, x[:2], x[2:], f, fl)
            st["pending"] = []

    def _emit(self, t, p, v, f, flags):
        prev = self._rows_out[-1] if self._rows_out else getattr(self, "_last_row", None)
        vals = np.array([p[0], p[1], v[0], v[1]], float)
        fd = np.asarray(f, float)
        if not np.all(np.isfinite(vals)) or not np.all(np.isfinite(fd)):
            flags = list(flags) + ["nonfinite_held"]
            if prev is not None:
                old = np.array([prev.x_m, prev.y_m, prev.vx_mps, prev.vy_mps])
                vals = np.where(np.isfinite(vals), vals, old)
                fd = np.where(np.isfinite(fd), fd, [prev.doppler_hz[n] for n in self.names])
            vals = np.nan_to_num(vals, nan=0.0, posinf=0.0, neginf=0.0)
            fd = np.nan_to_num(fd, nan=0.0, posinf=0.0, neginf=0.0)
            if self.method in ("paper", "baseline", "aoa"):
                self._state["p"] = vals[:2]
                self._state["v"] = vals[2:]
        seen = set()
        fl = tuple(x for x in flags if not (x in seen or seen.add(x)))
        row = TrackRow(float(t), *map(float, vals), dict(zip(self.names, map(float, fd))), fl)
        self._rows_out.append(row)

    def _take_rows(self):
        rows, self._rows_out = self._rows_out, []
        if rows:
            self._last_row = rows[-1]
        return rows


# -- the GR block -----------------------------------------------------------------------
class tracker(gr.basic_block):
    """GR block: message ``detections`` in (every receiver's detector connects
    here), track row batches out on ``track`` (track_sink's message schema).

    The track ends with the streams, however they end: an ``eos`` flag from every receiver,
    every upstream block done (a file or device source that simply stops), or ``tb.stop()``.
    Stopped before every receiver ended, the rows of the time already processed are
    published, each flagged ``interrupted``.
    hops / detected_hops: per receiver, the hops received and those with a detection.
    """

    def __init__(self, receivers, method="fusion", initial_position_m=None, hop_s=0.05,
                 offline=True, **kwargs):
        """receivers: the receiver list, or the path of a scenario YAML (then
        initial_position_m "scenario" takes the scenario's start, and its
        processing.tracker entries are keyword arguments)."""
        gr.basic_block.__init__(self, name="tracker", in_sig=None, out_sig=None)
        if isinstance(receivers, str):
            import inspect
            from .receiver_chain import block_overrides
            from .scenario import read_scenario
            scn = read_scenario(receivers)
            receivers = scn.receivers
            if isinstance(initial_position_m, str) and initial_position_m == "scenario":
                initial_position_m = scn.initial_position_m
            known = set(inspect.signature(Tracker.__init__).parameters) - {
                "self", "receivers", "method", "initial_position_m", "hop_s", "offline"}
            kwargs = {**block_overrides(scn, "tracker", known), **kwargs}
            hop_s = float((scn.processing.get("caf_detector") or {}).get("hop_s", hop_s))
            if "window_s" in (scn.processing.get("caf_detector") or {}):
                kwargs.setdefault("window_s", float(scn.processing["caf_detector"]["window_s"]))
        self.engine = Tracker(receivers, method, initial_position_m, hop_s, offline, **kwargs)
        self.num_bad = 0
        self.hops = {n: 0 for n in self.engine.names}
        self.detected_hops = {n: 0 for n in self.engine.names}
        self.interrupted = False
        self.stopped = threading.Event()  # set when stop() has published the last rows
        self.message_port_register_in(pmt.intern("detections"))
        self.message_port_register_out(pmt.intern("track"))
        self.set_msg_handler(pmt.intern("detections"), self.handle_detections)
        # GNU Radio marks a message-only block finished at the FIRST upstream "done": with one
        # detector per receiver that would drop the slower receivers' last hops. Finish only
        # once every receiver's detector is done.
        self._upstream_done = 0
        self.set_msg_handler(pmt.intern("system"), self.handle_system)

    @property
    def num_unknown(self):
        return sum(self.engine.unknown.values())

    def handle_detections(self, msg):
        try:
            det = detection.from_pmt(msg)
        except ValueError as e:
            self.num_bad += 1
            log.warning("tracker: %s", e)
            return
        if det.receiver in self.hops and "warmup" not in det.flags and \
                not ("eos" in det.flags and not det.valid):
            self.hops[det.receiver] += 1
            self.detected_hops[det.receiver] += bool(det.valid and det.count)
        self._publish(self.engine.push(det))

    def handle_system(self, msg):
        if pmt.is_pair(msg) and pmt.eqv(pmt.car(msg), pmt.intern("done")):
            self._upstream_done += 1
            if self._upstream_done < len(self.engine.names):
                return
            # the streams ended, with or without an eos tag; the scheduler may hand this
            # "done" over before the detections still queued (the receivers' last hops)
            port = pmt.intern("detections")
            while (queued := self.gateway.delete_head_nowait(port)) is not None:
                self.handle_detections(queued)
            self.finish()
        self.system_handler(msg)

    def start(self):
        self._upstream_done = 0
        self.stopped.clear()
        return True

    def stop(self):
        """Called by the scheduler as this block's thread ends: at the end of the streams
        (then finished already) and on tb.stop() (then the rows so far, flagged)."""
        if not self.engine.finished:
            self.interrupted = True
            self.finish(flag="interrupted")
        self.stopped.set()
        return True

    def _publish(self, rows):
        if rows:
            self.message_port_pub(pmt.intern("track"), rows_to_pmt(rows))

    def finish(self, flag=None):
        """End the track now: publish what remains (each row flagged `flag` if given)."""
        rows = self.engine.finish()
        if flag:
            rows = [dataclasses.replace(r, flags=tuple(r.flags) + (flag,)) for r in rows]
        self._publish(rows)
        drain_stopped_sinks()  # a sink whose thread ended before this one still writes them


# -- synthetic scenes (tests, measurements) ---------------------------------------------------
def paper_receivers(num_elements=8, spacing_m=0.081, axes_deg=(0.0, 10.0)):
    """The paper's geometry as we model it: eNBs ~200 m and ~220 m from their receivers."""
    return [
        {"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0],
         "carrier_hz": 1.85e9, "num_elements": num_elements,
         "array": {"spacing_m": spacing_m, "axis_deg": axes_deg[0]} if num_elements > 1 else None},
        {"name": "rx2", "position_m": [40.0, 0.0], "illuminator_m": [230.0, -100.0],
         "carrier_hz": 1.87e9, "num_elements": num_elements,
         "array": {"spacing_m": spacing_m, "axis_deg": axes_deg[1]} if num_elements > 1 else None},
    ]


class Trajectory:
    """Waypoints joined by straight lines with circular fillets (radius_m), flown at
    speed(t) = mean + amp * sin(2 pi t / period): smooth velocity, known everywhere."""

    def __init__(self, waypoints, radius_m=4.0, speed_mean=3.0, speed_amp=1.0, period_s=7.0):
        w = np.asarray(waypoints, float)
        segs = []          # ("line", a, b) / ("arc", centre, r, a0, dir)
        cur = w[0]
        for k in range(1, len(w) - 1):
            a, b, c = w[k - 1], w[k], w[k + 1]
            d1, d2 = (b - a) / np.linalg.norm(b - a), (c - b) / np.linalg.norm(c - b)
            turn = math.atan2(d1[0] * d2[1] - d1[1] * d2[0], d1 @ d2)
            tl = radius_m * math.tan(abs(turn) / 2)
            p1, p2 = b - d1 * tl, b + d2 * tl
            segs.append(("line", cur, p1))
            sgn = 1.0 if turn > 0 else -1.0
            centre = p1 + sgn * radius_m * np.array([-d1[1], d1[0]])
            a0 = math.atan2(p1[1] - centre[1], p1[0] - centre[0])
            segs.append(("arc", centre, radius_m, a0, sgn, abs(turn)))
            cur = p2
        segs.append(("line", cur, w[-1]))
        self.segs = segs
        self.lengths = np.array([np.linalg.norm(s[2] - s[1]) if s[0] == "line" else s[2] * s[5]
                                 for s in segs])
        self.cum = np.concatenate([[0], np.cumsum(self.lengths)])
        self.mean, self.amp, self.period = speed_mean, speed_amp, period_s
        # duration: solve s(T) = total length
        ts = np.linspace(0, 10 * self.cum[-1] / max(speed_mean - speed_amp, 0.5), 200001)
        self.duration_s = float(ts[np.searchsorted(self._s(ts), self.cum[-1]) - 1])

    def _s(self, t):
        w = 2 * np.pi / self.period
        return self.mean * t - self.amp / w * (np.cos(w * t) - 1)

    def _speed(self, t):
        return self.mean + self.amp * np.sin(2 * np.pi * t / self.period)

    def _at(self, s):
        k = min(int(np.searchsorted(self.cum, s, side="right")) - 1, len(self.segs) - 1)
        k = max(k, 0)
        u = s - self.cum[k]
        seg = self.segs[k]
        if seg[0] == "line":
            d = (seg[2] - seg[1]) / self.lengths[k]
            return seg[1] + d * u, d
        _, c, r, a0, sgn, _ = seg
        ang = a0 + sgn * u / r
        pos = c + r * np.array([math.cos(ang), math.sin(ang)])
        tang = sgn * np.array([-math.sin(ang), math.cos(ang)])
        return pos, tang

    def position(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        return np.array([self._at(min(s, self.cum[-1]))[0] for s in self._s(t)])

    def velocity(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        return np.array([self._at(min(s, self.cum[-1]))[1] * v for s, v in zip(self._s(t), self._speed(t))])


def paper_trajectory(name):
    """'u-shape' or 'triangle' about 30 m from the receivers of paper_receivers()."""
    if name == "u-shape":
        return Trajectory([(8, 34), (8, 20), (32, 20), (32, 34)], 4.0, 3.0, 1.0, 7.0)
    if name == "triangle":
        return Trajectory([(20, 18), (32, 18), (20, 36), (8, 18), (20, 18)], 3.0, 3.5, 1.0, 6.0)
    raise ValueError(f"trajectory must be 'u-shape' or 'triangle', got {name!r}")


def synthesize_detections(receivers, traj, hop_s=0.05, window_s=0.5, doppler_sigma_hz=0.0,
                          p_false=0.0, p_miss=0.0, aoa_sigma_deg=0.0, snr_db=30.0,
                          time_offsets_s=None, seed=0, span_hz=80.0, eos=True):
    """Detections of every receiver along traj (exact Doppler at each window centre,
    plus the requested impairments), time-ordered by receiver then hop."""
    rng = np.random.default_rng(seed)
    links = make_links(receivers)
    offs = time_offsets_s or {}
    out = []
    for r, l in zip(receivers, links):
        m = int(r.get("num_elements", 1) or 1)
        t = np.arange(window_s / 2 + offs.get(l.name, 0.0), traj.duration_s - window_s / 2, hop_s)
        P, V = traj.position(t), traj.velocity(t)
        f_true = geometry.bistatic_doppler_hz(P, V, l.tx, l.doppler_rx, l.wavelength)
        theta = aoa.true_angle_from_axis_deg(P, l.rx, l.axis_deg)
        for k in range(len(t)):
            dets = []        # (f, magnitude, snapshot)

            def snap(th, amp):
                if m < 2:
                    return np.ones(1, np.complex64) * amp
                a = geometry.steering_vector(th, m, r["array"]["spacing_m"], l.wavelength)
                noise = (rng.normal(size=m) + 1j * rng.normal(size=m)) * amp * 10 ** (-snr_db / 20) / math.sqrt(2)
                return (amp * a * np.exp(1j * rng.uniform(0, 2 * np.pi)) + noise).astype(np.complex64)
            if rng.uniform() >= p_miss:
                amp = 10.0 * (1 + 0.1 * rng.normal())
                th = float(np.clip(theta[k] + aoa_sigma_deg * rng.normal(), 0.0, 180.0))
                dets.append((f_true[k] + doppler_sigma_hz * rng.normal(), amp, snap(th, amp)))
            if rng.uniform() < p_false:
                amp = 10.0 * rng.uniform(0.5, 1.5)
                dets.append((rng.uniform(-span_hz, span_hz), amp, snap(rng.uniform(0, 180), amp)))
            order = rng.permutation(len(dets))
            dets = [dets[j] for j in order]
            if dets:
                best = max(dets, key=lambda d: d[1])
                base_f, base_m = best[0], best[1]
            else:
                base_f, base_m = rng.uniform(-span_hz, span_hz), 1.0
            out.append(detection.Detections(
                receiver=l.name, time_s=float(t[k]), hop_index=k, valid=True, flags=(),
                doppler_hz=np.array([d[0] for d in dets]), magnitude=np.array([d[1] for d in dets]),
                threshold=np.full(len(dets), 3.0), snr_db=np.full(len(dets), 20.0),
                delay_samples=np.zeros(len(dets), np.int32), baseline_doppler_hz=float(base_f),
                baseline_magnitude=float(base_m),
                snapshots=np.array([d[2] for d in dets], np.complex64).reshape(len(dets), max(m, 1))))
        if eos:
            out.append(detection.Detections(receiver=l.name, time_s=float(t[-1] + hop_s),
                                            hop_index=len(t), valid=False, flags=("eos",),
                                            snapshots=np.zeros((0, max(m, 1)), np.complex64)))
    return out


def position_errors_m(rows, traj):
    """|track - truth| at each row time."""
    if not rows:
        return np.array([np.inf])
    t = np.array([r.time_s for r in rows])
    p = np.array([[r.x_m, r.y_m] for r in rows])
    return np.linalg.norm(p - traj.position(t), axis=1)


def measure(seeds=(0, 1, 2), doppler_sigma_hz=0.2, p_false=0.05, p_miss=0.05, aoa_sigma_deg=1.5):
    """The error table of docs/tracking.md: p50/p90 (m) per method and trajectory."""
    cases = [("paper, known start", "paper", True), ("paper, AoA start", "paper", False),
             ("baseline, known start", "baseline", True), ("aoa triangulation", "aoa", False),
             ("fusion, known start", "fusion", True), ("fusion, AoA start", "fusion", False)]
    rec = paper_receivers()
    table = []
    for name in ("u-shape", "triangle"):
        traj = paper_trajectory(name)
        dets = [synthesize_detections(rec, traj, doppler_sigma_hz=doppler_sigma_hz, p_false=p_false,
                                      p_miss=p_miss, aoa_sigma_deg=aoa_sigma_deg,
                                      time_offsets_s={"rx2": 0.013}, seed=s) for s in seeds]
        for label, method, known in cases:
            errs = []
            for d in dets:
                tr = Tracker(rec, method, traj.position(0.0)[0] if known else None)
                errs.append(position_errors_m(tr.run(d), traj))
            e = np.concatenate(errs)
            table.append((name, label, float(np.percentile(e, 50)), float(np.percentile(e, 90)),
                          float(e.max())))
    return table


def main(argv=()):
    """Print the error table: main(["sigma=0.2"]) (Doppler noise in Hz)."""
    logging.basicConfig(level=logging.ERROR)
    args = dict(a.split("=") for a in argv)
    tab = measure(doppler_sigma_hz=float(args.get("sigma", 0.2)))
    print(f"{'trajectory':10s} {'case':24s} {'p50 m':>7s} {'p90 m':>7s} {'max m':>7s}")
    for name, label, p50, p90, mx in tab:
        print(f"{name:10s} {label:24s} {p50:7.3f} {p90:7.3f} {mx:7.3f}")
