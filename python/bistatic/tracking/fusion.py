# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The fusion EKF: state [x, y, vx, vy] (constant velocity, white acceleration), measurements
the bistatic Doppler of every receiver and the AoA of every array (records.DopplerMeasurement,
AoaMeasurement, DetectionSet), Huber-weighted and gated innovations, RTS smoothing."""

import math

import numpy as np

from .. import geometry
from .records import AoaMeasurement, DetectionSet, DopplerMeasurement


def truncated_normal_moments(a, b):
    """Mean and variance of the standard normal truncated to (a, b), a < b (either may be
    infinite), computed on the side of the tails so that far intervals keep their digits."""
    if a > 0:                       # reflect: the interval then reaches below 0
        mean, var = truncated_normal_moments(-b, -a)
        return -mean, var
    s2 = math.sqrt(2.0)
    cdf_a = 0.5 * math.erfc(-a / s2)
    # Z = Phi(b) - Phi(a): from the lower tail when b <= 0, else 1 - both tails
    z = 0.5 * math.erfc(-b / s2) - cdf_a if b <= 0 else 1.0 - 0.5 * math.erfc(b / s2) - cdf_a
    if not z > 0:
        # both edges far in one tail: the mass sits at the near edge b
        return b, 0.0
    pdf = lambda u: 0.0 if math.isinf(u) else math.exp(-0.5 * u * u) / math.sqrt(2 * math.pi)
    xpdf = lambda u: 0.0 if math.isinf(u) else u * pdf(u)
    pa, pb = pdf(a), pdf(b)
    mean = (pa - pb) / z
    var = 1.0 + (xpdf(a) - xpdf(b)) / z - mean * mean
    return mean, min(max(var, 0.0), 1.0)


def notch_peak_table(notch_hz, window_s, cit_s, fc_max_hz=20.0, fc_step_hz=0.05,
                     rate_max_hz_per_s=40.0, rate_step_hz_per_s=2.5, phases=4):
    """The Doppler the detector reports for an echo whose Doppler sweeps linearly, f(t) = fc +
    r t, through the canceller's notch: (fcs, rates, mean, var), mean[r, f] the detection
    nearest fc (NaN: none within 3 Hz, a miss), var its variance over the canceller's sub-CIT
    grid (phases placements: the tracker does not know where the sub-CITs lie).

    Why: the canceller subtracts, per sub-CIT of cit_s, the echo's projection on the
    zero-Doppler reference estimated over 2 cit_s (what is left of an echo is its part away
    from 0 Hz), and the detector takes the Hann-tapered CAF's peak on a 1 / window_s grid,
    refined on a grid twice as fine (parabola on the log), outside |f| < notch_hz. A window
    whose Doppler reaches within the taper's resolution of the notch loses the slow side of
    its spectrum: its peak moves outward, by up to the distance to the edge (an echo inside
    the notch is reported at ~notch + 0.3 Hz when its sweep carries energy there), and
    slightly inward just beyond (the removed part's sidelobe). The same slow-time chain is
    simulated here (numpy, unit echo, no noise) on a grid of |fc| and |r|: g(-fc, r) =
    -g(fc, r) (time reversal) and g(fc, -r) = g(fc, r) (conjugation), so the table holds
    fc, r >= 0."""
    W, c = float(window_s), float(cit_s)
    n = 64 if W <= 0 else max(int(round(W * 128.0)), 16)
    fs = n / W
    nfft = 2 * n
    half_span = W / 2 + 2 * c
    ns = int(math.ceil(half_span * fs))
    t = (np.arange(-ns, ns) + 0.5) / fs
    win = (t >= -W / 2) & (t < W / 2)
    taper = 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(win.sum()) + 0.5) / win.sum())
    taper /= taper.sum()
    fcs = np.arange(0.0, fc_max_hz + 1e-9, fc_step_hz)
    rates = np.arange(0.0, rate_max_hz_per_s + 1e-9, rate_step_hz_per_s)
    ff = (np.arange(nfft) - nfft // 2) * fs / nfft
    jc = np.arange(2, nfft - 2, 2)                      # the coarse bins with both neighbours
    cf = ff[jc]
    rows = np.arange(len(fcs))
    out = np.full((phases, len(rates), len(fcs)), np.nan)
    tone = np.exp(2j * np.pi * fcs[:, None] * t)
    for p in range(phases):
        cs = np.arange(-half_span - c, half_span + c, c) + (p + 0.5) / phases * c
        # the sub-CITs' coefficients interpolated linearly between their centres
        j = np.clip(np.searchsorted(cs, t) - 1, 0, len(cs) - 2)
        a = (t - cs[j]) / c
        M = np.zeros((len(t), len(cs)))
        M[np.arange(len(t)), j] = 1 - a
        M[np.arange(len(t)), j + 1] = a
        # each sub-CIT's coefficient: the mean over the 2 cit_s centred on it
        A = np.stack([((t >= ck - c) & (t < ck + c)).astype(float) for ck in cs], 1)
        A /= np.maximum(A.sum(0), 1.0)
        # the canceller's output on the window: X (I - A M^T) there
        P = (np.eye(len(t)) - A @ M.T)[:, win] * taper
        for ri, r in enumerate(rates):
            X = tone * np.exp(1j * np.pi * r * t * t)
            S = np.abs(np.fft.fftshift(np.fft.fft(X @ P, nfft), axes=1))
            lg = np.log(np.maximum(S, 1e-300))
            C, Cl, Cr = S[:, jc], S[:, jc - 2], S[:, jc + 2]
            ok = (np.abs(cf) >= notch_hz - 1e-9) & (C > Cl) & (C >= Cr)
            # the fine sample within one of the coarse bin's, then the parabola through it
            jb = jc - 1 + np.argmax(np.stack([S[:, jc - 1], C, S[:, jc + 1]], 1), axis=1)
            lo, mid, hi = (np.take_along_axis(lg, jb + k, 1) for k in (-1, 0, 1))
            den = lo - 2 * mid + hi
            neg = den < 0
            d = np.where(neg, np.clip(0.5 * (lo - hi) / np.where(neg, den, -1.0), -0.5, 0.5), 0.0)
            f = (jb + d - nfft // 2) * fs / nfft
            ok &= np.abs(f) >= notch_hz - 1e-9
            dist = np.where(ok, np.abs(f - fcs[:, None]), np.inf)
            best = np.argmin(dist, 1)
            g = f[rows, best]
            g[dist[rows, best] > 3.0] = np.nan
            out[p, ri] = g
    n_ok = np.isfinite(out).sum(0)
    with np.errstate(all="ignore"):
        mean = np.nansum(out, 0) / n_ok
        var = np.nansum((out - mean) ** 2, 0) / n_ok
    # a miss in most placements: the model says no detection there
    mean[n_ok * 2 <= phases] = np.nan
    return fcs, rates, mean, np.where(np.isfinite(mean), var, np.nan)


_NOTCH_TABLES = {}


def _notch_table(notch_hz, window_s, cit_s):
    """notch_peak_table, made once per (notch, window, sub-CIT) in a process."""
    key = (round(notch_hz, 6), round(window_s, 6), round(cit_s, 6))
    if key not in _NOTCH_TABLES:
        _NOTCH_TABLES[key] = notch_peak_table(notch_hz, window_s, cit_s)
    return _NOTCH_TABLES[key]


class FusionEKF:
    """EKF on [x, y, vx, vy], measurements: bistatic Doppler and AoA bearings.

    accel_mps2: white acceleration (process noise); doppler_sigma_hz, aoa_sigma_deg:
    measurement sigmas (an AoA measurement's own sigma_deg replaces aoa_sigma_deg; the AoA's
    grows as 1/sin(theta) toward endfire); huber_k: innovations beyond huber_k sigma are
    down-weighted; gate_sigma: beyond it they are rejected;
    associate_chi2: the joint (Doppler, AoA) distance within which a detection is associated
    (chi-square, 2 degrees of freedom, 99 %).
    notch_hz, window_s: the detector's notch (|f| below it is never detected) and CAF window;
    canceller_cit_s: the multicit canceller's sub-CIT (s), which shapes what the notch leaves
    of an echo next to it (notch_peak_table).
    A window whose Doppler sweeps into the notch holds the echo only for the part outside it:
    a detection there is moved outward of the window centre's Doppler by the canceller's
    removal of the slow part (notch_peak_table, the module's canceller and detector simulated
    on a linear sweep; _notch_corrected inverts it at the receiver's rate), or, beyond that
    model, widened (_notch_r); a miss only says that enough of the window was inside
    (_half_sweep_hz).
    A Doppler innovation beyond MANOEUVRE_SIGMA scales that step's process noise (step()).
    aoa_bias_sigma_deg > 0: every array's bearing error has a bias (a calibration residual, an
    element phase error, the direct path's residue in the snapshot) besides its noise, a state
    of its own, so that the hundreds of bearings of a flight, whose errors share that bias,
    tell the position no better than the bias allows: without it they average to a
    sigma/sqrt(N) that is not there and pull a known start by the bias times the range. The
    state is then [x, y, vx, vy, one bias per array] (rows, rts: the first four).
    The bias is an offset c of cos(theta), rad (its angle at broadside): a phase slope across
    the elements (what a calibration from a direct path with clutter beside it leaves, an LO
    phase ramp) shifts the spatial frequency k d cos(theta) by a constant, so the angle moves
    by -c / sin(theta), growing toward endfire; an offset of the angle itself cannot follow
    that over a flight's range of angles. Prior sigma
    aoa_bias_sigma_deg, a random walk of aoa_bias_walk_deg per sqrt(s) while the array is
    calibrated (the calibrator re-estimates its gains every sub-CIT, the bias moves with them).
    An array the tracker treats as not calibrated (its bearings come with a sigma of their
    own: engine._bias_sigma_deg) keeps its raw element phases, fixed: once it has been so for
    UNCALIBRATED_HOLD_S, its bias is what its element phase errors measured on the echo imply
    (aoa.PhaseErrorMonitor.bias_sigma_deg at broadside, through the estimator's
    phase_error_monitor: the slope's sigma of phase errors whose non-plane part is measured),
    taken once as a measurement c = 0 with that sigma, and it does not walk; becoming
    calibrated later (new gains divided in) re-opens it by the prior. Not when the tracker
    removed a bias fitted from the Doppler from its bearings (links.Link.cos_offset_removed):
    what is left is that fit's error. (Measured effect: docs/results.md.)
    """

    # an array's bearings not calibrated for this long (s, continuously) are its raw element
    # phases, not a calibrator's settling (the calibrators here settle within 0.7 s)
    UNCALIBRATED_HOLD_S = 2.0

    def __init__(self, links, sides, accel_mps2=1.0, doppler_sigma_hz=0.5, aoa_sigma_deg=2.0,
                 huber_k=2.0, gate_sigma=6.0, associate_chi2=9.2, notch_hz=0.0, window_s=0.0,
                 canceller_cit_s=0.25, aoa_bias_sigma_deg=0.0, aoa_bias_walk_deg=0.0):
        self.links = links
        self.sides = sides
        self.q = float(accel_mps2) ** 2
        self.r_dop = float(doppler_sigma_hz) ** 2
        self.r_aoa = math.radians(aoa_sigma_deg) ** 2
        # per array receiver the index of its bearing bias in the state (none: 0 sigma)
        self.bias_sigma_rad = math.radians(float(aoa_bias_sigma_deg))
        self.bias_walk_rad2_per_s = math.radians(float(aoa_bias_walk_deg)) ** 2
        arrays = [i for i, l in enumerate(links) if getattr(l, "estimator", None) is not None]
        self.bias_index = {i: 4 + k for k, i in enumerate(arrays)} \
            if self.bias_sigma_rad > 0 else {}
        self.n = 4 + len(self.bias_index)
        # per array with a bias state: since when its bearings are not calibrated (None:
        # calibrated or not seen), whether its bias was set from its element phase errors
        self._uncal_since = {}
        self._bias_from_phases = {}
        self.huber_k = float(huber_k)
        self.gate = float(gate_sigma)
        self.associate_chi2 = float(associate_chi2)
        self.doppler_chi2 = 6.63     # chi-square, 1 degree of freedom, 99 %
        self.notch_hz = float(notch_hz)
        self.window_s = float(window_s)
        self.canceller_cit_s = float(canceller_cit_s)
        # per receiver, the measured Doppler's rate of change now (Hz/s; see _half_sweep_hz)
        self.doppler_rate_hz_per_s = [0.0] * len(links)
        self._notch_reach = None   # _notch_reach_hz, once the table is made
        self._reset_notch_state()
        # the gap filler's value stands for a detection within this of it (same echo)
        self.same_echo_hz = 2.0
        # the sigma of a bearing the joint gate rejected while its Doppler fits (deg): as an
        # uncalibrated array's (engine.Tracker's uncalibrated_aoa_sigma_deg)
        self.inconsistent_aoa_sigma_deg = 10.0
        self.hist = []          # per step one array: t, x_pred, P_pred, x_filt, P_filt, F
        self.x = None
        self.P = None
        self.t = None
        self.num_rejected = 0

    def start(self, t, p, p_sigma, v, v_sigma, p_cov=None):
        """p_cov: the start's 2 x 2 position covariance (replaces p_sigma's)."""
        nb = self.n - 4
        self.x = np.array([p[0], p[1], v[0], v[1]] + [0.0] * nb, float)
        self.P = np.diag([p_sigma ** 2] * 2 + [v_sigma ** 2] * 2 + [self.bias_sigma_rad ** 2] * nb)
        if p_cov is not None:
            self.P[:2, :2] = np.asarray(p_cov, float)
        self.t = float(t)
        self.hist = []
        self._reset_notch_state()
        self._uncal_since = {}
        self._bias_from_phases = {}

    def _FQ(self, dt):
        F = np.eye(self.n)
        F[0, 2] = F[1, 3] = dt
        q = self.q
        Q = np.zeros((self.n, self.n))
        for i, b in self.bias_index.items():
            # an uncalibrated array's raw element phases are fixed: no walk
            if not self._bias_from_phases.get(i):
                Q[b, b] = self.bias_walk_rad2_per_s * dt
        Q[:2, :2] = np.eye(2) * q * dt ** 3 / 3
        Q[:2, 2:4] = Q[2:4, :2] = np.eye(2) * q * dt ** 2 / 2
        Q[2:4, 2:4] = np.eye(2) * q * dt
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

    def _update_interval(self, m):
        """lo < f < hi (the echo in the detector's notch, m.interval_hz). A prediction inside
        gets no news: every f there explains the miss equally well, and the next hop's miss
        is the same observation again (the CAF windows overlap many hops), so pulling it
        toward the interval's middle at every hop would pin the track there. A prediction
        outside is the Gaussian prediction of f truncated to the interval, whose edges are
        known to the Doppler sigma (f + e, e ~ N(0, doppler_sigma_hz^2 / m.weight), truncated;
        weight 0: 1; the caller spreads one CAF window's miss over its hops so), replaced
        by its mean and variance; one farther out than gate_sigma is rejected like any
        outlier."""
        dm = self._doppler_model(m.receiver, m.offset_s)
        if dm is None:
            return True
        mu, H = dm
        lo, hi = m.interval_hz
        # the window's centre may lie beyond the edge by what the Doppler sweeps in half a
        # window: the miss is of the window, most of which was inside
        half_sweep = self._half_sweep_hz(m.receiver)
        lo, hi = lo - (half_sweep if lo < 0 else 0.0), hi + (half_sweep if hi > 0 else 0.0)
        if lo <= mu <= hi:
            return True
        PH = self.P @ H
        # the edge's Doppler sigma, r_dop / weight (weight 0: the interval's default, 1)
        G = float(H @ PH) + self.r_dop / (m.weight if m.weight > 0 else 1.0)
        sg = math.sqrt(G)
        a, b = (lo - mu) / sg, (hi - mu) / sg
        if a > self.gate or b < -self.gate:
            self.num_rejected += 1
            return False
        mean, var = truncated_normal_moments(a, b)
        self.x = self.x + PH * (mean / sg)
        self.P = self.P - np.outer(PH, PH) * ((1.0 - var) / G)
        self.P = 0.5 * (self.P + self.P.T)
        return True

    def _half_sweep_hz(self, i):
        """How far receiver i's Doppler moves within half a CAF window: |df/dt| window_s / 2,
        df/dt the rate of its measured Doppler (doppler_rate_hz_per_s, set per step by the
        caller; the constant-velocity state has no turn in it)."""
        return abs(self.doppler_rate_hz_per_s[i]) * 0.5 * self.window_s

    def _notch_r(self, i, f):
        """Extra variance of a detection at f whose window reaches into the notch: the part
        of the window left outside the notch sweeps from the edge to |f| + half a sweep, and
        its Doppler is off the centre's by up to half that overlap (taken as one sigma)."""
        if self.notch_hz <= 0 or not math.isfinite(f):
            return 0.0
        overlap = self.notch_hz + self._half_sweep_hz(i) - abs(f)
        return (0.5 * overlap) ** 2 if overlap > 0 else 0.0

    # the notch model's error besides its sub-CIT spread: a fraction of its shift (the
    # canceller's regularized projection, interpolated filters and decimation are simulated as
    # a plain mean, a white reference; measured on the campaign's and the independent
    # recordings' crossings: 0.1-0.3 Hz left of 0.6-0.9 Hz shifts, on real LTE more)
    NOTCH_MODEL_ERROR = 0.25

    def _reset_notch_state(self):
        # per receiver: the last step time of a miss in the notch (an interval), and the
        # (time, Doppler) of the detections taken, the notch's shift removed
        self._notch_miss_s = [None] * len(self.links)
        self._taken = [[] for _ in self.links]

    def _notch_reach_hz(self):
        """The highest Doppler the notch table reports, at any rate (Hz)."""
        if self._notch_reach is None:
            mean = _notch_table(self.notch_hz, self.window_s, self.canceller_cit_s)[2]
            self._notch_reach = float(np.nanmax(mean))
        return self._notch_reach

    def _table_row(self, r):
        """The notch table's (fcs, reported Doppler, variance) at rate |r| (interpolated),
        from the lowest fc reported on, the Doppler made non-decreasing; None beyond it."""
        fcs, rates, mean, var = _notch_table(self.notch_hz, self.window_s, self.canceller_cit_s)
        r = abs(r)
        dr = rates[1] - rates[0]
        if not r < rates[-1]:
            return None
        ri = int(r / dr)
        wr = r / dr - ri
        g = (1 - wr) * mean[ri] + wr * mean[ri + 1]
        v = (1 - wr) * var[ri] + wr * var[ri + 1]
        bad = np.nonzero(~np.isfinite(g))[0]
        k0 = bad[-1] + 1 if len(bad) else 0
        if k0 >= len(fcs) - 10:
            return None
        return fcs[k0:], np.maximum.accumulate(g[k0:]), v[k0:]

    # the span of taken detections the notch model's rate is fitted over (s), and how old the
    # newest may be (a crossing's gap, a CAF window or two, is bridged by the rate before it)
    NOTCH_RATE_SPAN_S = 0.3
    NOTCH_RATE_MAX_AGE_S = 1.5

    def _notch_rate_hz_per_s(self, i):
        """Receiver i's Doppler rate for the notch model: the slope of its taken detections,
        the notch's shift removed, over NOTCH_RATE_SPAN_S before the newest (the caller's
        rate, from the filler's samples, is what the notch bends: detections slowed by it on
        the way in, the filler's line too steep across); the caller's without three of them
        within NOTCH_RATE_MAX_AGE_S."""
        h = self._taken[i]
        if not h or self.t is None or self.t - h[-1][0] > self.NOTCH_RATE_MAX_AGE_S:
            return self.doppler_rate_hz_per_s[i]
        t_last = h[-1][0]
        pts = [(t, f) for t, f in h if t >= t_last - self.NOTCH_RATE_SPAN_S - 1e-9]
        if len(pts) < 3:
            return self.doppler_rate_hz_per_s[i]
        ts = np.array([p[0] for p in pts])
        fs = np.array([p[1] for p in pts])
        return float(np.polyfit(ts - ts.mean(), fs, 1)[0])

    def _notch_corrected(self, i, z):
        """(the window centre's Doppler fc that the detector reports at z, its variance) for a
        detection at z of receiver i, from notch_peak_table at the receiver's Doppler rate
        (_notch_rate_hz_per_s): the table inverted on z's side of zero (the reported Doppler
        grows with fc, with a slope near 0.2-0.6 next to the notch edge, where the canceller
        removed the slow part of the echo: there one Hz of fc moves the peak by a fraction of
        a Hz, and the variance grows by 1 / slope^2). Not against the prediction: a
        crossing's first detection on the far side finds the constant-velocity prediction
        still on the near side (a turn's Doppler rate is not in the state), where a model
        linearised at the prediction would say nothing. Coming out (a miss in the notch within
        the last CAF window) the echo swept through it; on the way in the window's later half
        is not seen yet: the echo may sweep on through the notch (the table's shift) or slow
        down and stay at its edge (a hover, a turn back: near-zero-4s, about no shift), so
        half the shift, and that half as a sigma. None where the model does not apply: no
        notch, z inside it (a pseudo-measurement), z at or below the lowest Doppler the model
        reports (an echo lingering at the edge: nothing to undo), or beyond the table
        (_notch_r's widening then)."""
        if self.notch_hz <= 0 or self.window_s <= 0 or abs(z) < self.notch_hz - 1e-9:
            return None
        # beyond the highest Doppler the table reports at any rate no row can invert z: most
        # detections, which need neither the rate's fit nor a row
        if not abs(z) < self._notch_reach_hz():
            return None
        row = self._table_row(self._notch_rate_hz_per_s(i))
        if row is None:
            return None
        f_s, gm, v = row
        za = abs(z)
        if not gm[0] < za < gm[-1]:
            return None
        fc = float(np.interp(za, gm, f_s))
        # the slope over +-0.25 Hz (finer steps are the peak refinement's grid)
        lo, hi = max(fc - 0.25, f_s[0]), min(fc + 0.25, f_s[-1])
        slope = max((np.interp(hi, f_s, gm) - np.interp(lo, f_s, gm)) / (hi - lo), 0.05)
        shift = za - fc
        ex = float(np.interp(fc, f_s, v)) + (self.NOTCH_MODEL_ERROR * shift) ** 2
        t_miss = self._notch_miss_s[i]
        if not (t_miss is not None and self.t - t_miss <= self.window_s + 1e-9):
            shift *= 0.5
            fc = za - shift
            slope = 0.5 * (slope + 1.0)
            ex += shift ** 2
        return math.copysign(fc, z), (self.r_dop + ex) / slope ** 2 - self.r_dop

    def _notch_step(self, t, meas):
        """Per step, before the updates: the receivers missed in the notch now."""
        for m in meas:
            if isinstance(m, DopplerMeasurement) and m.interval_hz is not None:
                self._notch_miss_s[m.receiver] = t

    def _taken_detection(self, i, t, z):
        """Receiver i takes a detection at z Hz, time t: kept with the notch's shift removed
        (the notch model's rate, _notch_rate_hz_per_s)."""
        if abs(z) < self.notch_hz - 1e-9:
            return
        nc = self._notch_corrected(i, z)
        h = self._taken[i]
        h.append((t, z if nc is None else nc[0]))
        while h and h[0][0] < t - 2 * self.NOTCH_RATE_SPAN_S:
            h.pop(0)

    def _detection_model(self, i, off, z):
        """(the measured Doppler of a detection at z, the predicted one, H, extra variance) of
        receiver i, or None at a degenerate position: the notch model (_notch_corrected)
        where it applies, else z and _notch_r's widening."""
        dm = self._doppler_model(i, off)
        if dm is None:
            return None
        mu, H = dm
        nc = self._notch_corrected(i, z) if math.isfinite(z) else None
        if nc is None:
            return z, mu, H, self._notch_r(i, z)
        return nc[0], mu, H, nc[1]

    def _doppler_model(self, i, off):
        """(predicted Doppler, H) of receiver i, or None at a degenerate position."""
        l = self.links[i]
        x, y, vx, vy = self.x[:4].tolist()
        m = geometry.doppler_and_gradient(x + vx * off, y + vy * off, vx, vy, l.tx, l.doppler_rx,
                                          l.wavelength)
        if m is None:
            return None
        f, (rowx, rowy), (hpx, hpy) = m
        H = np.zeros(self.n)
        H[:4] = hpx, hpy, rowx + hpx * off, rowy + hpy * off
        return f, H

    def _aoa_model(self, i, theta, off, sigma_deg=math.nan):
        """(measured bearing, predicted bearing, H, R) of receiver i, or None; sigma_deg: the
        measurement's sigma (NaN: aoa_sigma_deg)."""
        l = self.links[i]
        x, y, vx, vy = self.x[:4].tolist()
        dx, dy = x + vx * off - float(l.aoa_rx[0]), y + vy * off - float(l.aoa_rx[1])
        r2 = dx * dx + dy * dy
        if r2 < 1e-6 or not math.isfinite(theta):
            return None
        # the ULA's side is the predicted position's: the track may cross the axis line
        bearing = math.atan2(dy, dx)
        side = geometry.side_of_axis(bearing, l.axis_deg)
        z = math.radians(l.axis_deg + side * theta)
        hx, hy = -dy / r2, dx / r2
        # a ULA's angle error grows as 1/sin(theta) toward endfire
        r = self.r_aoa if not math.isfinite(sigma_deg) else math.radians(sigma_deg) ** 2
        R = r / max(math.sin(math.radians(theta)), 0.25) ** 2
        H = np.zeros(self.n)
        H[:4] = hx, hy, hx * off, hy * off
        b = self.bias_index.get(i)
        if b is not None:
            # the measured cos(theta) is the true one plus the bias c: the angle from the axis
            # moves by -c / sin(theta) (sin clipped as R's)
            sn = max(abs(math.sin(bearing - math.radians(l.axis_deg))), 0.25)
            bearing -= side * self.x[b] / sn
            H[b] = -side / sn
        return z, bearing, H, R

    def _track_calibration(self, t, meas):
        """Follow each array's calibration state through its bearings' sigmas (finite: the
        tracker treats the array as not calibrated) and re-open its bias (a process noise of
        this step: before the prediction is stored); returns the arrays whose bias is now
        set from their element phase errors, as (receiver, sigma rad) for the update."""
        out = []
        seen = {}
        for m in meas:
            if isinstance(m, DetectionSet):
                seen[m.receiver] = seen.get(m.receiver, False) or math.isfinite(m.aoa_sigma_deg)
            elif isinstance(m, AoaMeasurement) and math.isfinite(m.aoa_deg):
                seen[m.receiver] = seen.get(m.receiver, False) or math.isfinite(m.sigma_deg)
        for i, uncal in seen.items():
            b = self.bias_index.get(i)
            if b is None:
                continue
            if not uncal:
                self._uncal_since[i] = None
                if self._bias_from_phases.get(i):
                    # new gains divided in: the calibration's own residual bias, as at the start
                    self._bias_from_phases[i] = False
                    self.P[b, b] += self.bias_sigma_rad ** 2
                continue
            if self._uncal_since.get(i) is None:
                self._uncal_since[i] = t
            if self._bias_from_phases.get(i) is not None or \
                    t - self._uncal_since[i] < self.UNCALIBRATED_HOLD_S:
                continue
            mon = self.links[i].estimator.phase_error_monitor
            sg = mon.bias_sigma_deg(90.0) if mon is not None else math.nan
            if self.links[i].cos_offset_removed != 0.0:
                # a bias fitted from the Doppler was removed: the rest is that fit's error,
                # which the element phases do not tell (they would pin the bias to the phases'
                # small sigma around zero, where the fit's residual is not)
                sg = math.nan
            if math.isfinite(sg) and math.radians(sg) < self.bias_sigma_rad:
                out.append((i, max(math.radians(sg), 1e-6)))
                self._bias_from_phases[i] = True
        return out

    def _set_bias(self, i, sigma_rad):
        """The measurement c = 0 +- sigma_rad of array i's bias (no gate: not a bearing)."""
        b = self.bias_index[i]
        PH = self.P[:, b].copy()
        S = float(PH[b]) + sigma_rad ** 2
        self.x = self.x - PH * (float(self.x[b]) / S)
        self.P = self.P - np.outer(PH, PH) / S
        self.P = 0.5 * (self.P + self.P.T)

    def outside_notch(self, i, freqs, off, t):
        """Index of the detection (Doppler freqs, offset off) that places receiver i's echo
        outside the notch where the gap filler bridged a miss, or None. The filler follows
        the echo at a bounded rate (max_rate_hz_per_s); an echo that crosses zero faster (a
        tight turn: the campaign's reach 150 Hz/s) leaves its gate, and the filler's value
        then stays at the notch it entered. A detection on the side of a prediction that lies
        beyond the notch, that the prediction explains within the 1-degree-of-freedom 99 %
        gate, is the echo: the notch's interval there would be a false statement."""
        if self.notch_hz <= 0 or not len(freqs):
            return None
        # the prediction to the step's time t (step()'s, before a manoeuvre widens it)
        x, P = self.x, self.P
        _, _, self.x, self.P = self._predicted(t)
        try:
            dm = self._doppler_model(i, off)
            if dm is None:
                return None
            mu = dm[0]
            if abs(mu) <= self.notch_hz:
                return None
            best, best_d2 = None, self.doppler_chi2
            for k, f in enumerate(freqs):
                if not (math.isfinite(f) and abs(f) > self.notch_hz and f * mu > 0):
                    continue
                zc, h, H, ex = self._detection_model(i, off, f)
                d2 = self._distance2(zc, h, H, self.r_dop + ex)
                if d2 < best_d2:
                    best, best_d2 = k, d2
            return best
        finally:
            self.x, self.P = x, P

    def _distance2(self, z, h, H, R, angle=False):
        nu = z - h
        if angle:
            nu = (nu + math.pi) % (2 * math.pi) - math.pi
        return nu * nu / float(H @ self.P @ H + R)

    def _associate(self, i, freqs, thetas, off, sigma_deg=math.nan):
        """Index of the detection nearest the prediction (Doppler and AoA, normalized), or
        None when none is inside the gate."""
        dm = self._doppler_model(i, off)
        if dm is None or not len(freqs):
            return None
        best, best_d2 = None, self.associate_chi2
        for k, (f, th) in enumerate(zip(freqs, thetas)):
            if not math.isfinite(f):
                continue
            zc, h, H, ex = self._detection_model(i, off, f)
            d2 = self._distance2(zc, h, H, self.r_dop + ex)
            am = self._aoa_model(i, th, off, sigma_deg)
            if am is not None:
                d2 += self._distance2(*am, angle=True)
            if d2 < best_d2:
                best, best_d2 = k, d2
        return best

    # see step(): the normalized Doppler innovation that marks a manoeuvre, and the largest
    # factor on the step's process noise (25: 5 x accel_mps2, 15 m/s^2 at the default 3)
    MANOEUVRE_SIGMA = 3.0
    MANOEUVRE_Q_MAX = 25.0

    def _max_doppler_innovation(self, meas):
        """The largest |innovation| / sigma of meas' plain Doppler measurements (not an
        interval, weight > 0) against the prediction; 0 without one."""
        d2 = 0.0
        for m in meas:
            if isinstance(m, DopplerMeasurement) and m.interval_hz is None and m.weight > 0 \
                    and math.isfinite(m.doppler_hz):
                dm = self._doppler_model(m.receiver, m.offset_s)
                if dm is None:
                    continue
                # a detection the notch moved: the Doppler it stands for
                nc = self._notch_corrected(m.receiver, m.doppler_hz)
                z, ex = (m.doppler_hz, 0.0) if nc is None else nc
                d2 = max(d2, self._distance2(z, dm[0], dm[1], self.r_dop / m.weight + ex))
        return math.sqrt(d2)

    def _predicted(self, t):
        """F and Q of the step to t, and the state and covariance predicted with them."""
        F, Q = self._FQ(max(t - self.t, 0.0))
        return F, Q, F @ self.x, F @ self.P @ F.T + Q

    def step(self, t, meas):
        """Predict to t, update with meas (DopplerMeasurement, AoaMeasurement, DetectionSet);
        a DetectionSet updates with the detection the prediction explains best (with the gap
        filler's value at t when that is the same echo). Returns the flags of the step."""
        P0 = self.P
        F, Q, self.x, self.P = self._predicted(t)
        # a manoeuvre: a Doppler the prediction's spread does not explain (beyond
        # MANOEUVRE_SIGMA) says the white acceleration's q, a mean over the flight, is too
        # small for this step (the campaign's accelerations: median 0.05-1.2, p99 2-11 m/s^2);
        # the step's process noise is scaled so that the spread explains it at that sigma
        # (at most MANOEUVRE_Q_MAX), instead of the gate rejecting the echo as an outlier
        z = self._max_doppler_innovation(meas)
        if z > self.MANOEUVRE_SIGMA:
            Q = Q.copy()   # the motion's: an array's bias does not turn with the drone
            Q[:4, :4] *= min((z / self.MANOEUVRE_SIGMA) ** 2, self.MANOEUVRE_Q_MAX)
            self.P = F @ P0 @ F.T + Q
        self._notch_step(t, meas)
        from_phases = self._track_calibration(t, meas) if self.bias_index else []
        xp, Pp = self.x.copy(), self.P.copy()
        self.t = t
        for i, sg in from_phases:
            self._set_bias(i, sg)
        flags = []
        expanded = []
        for m in meas:
            if not isinstance(m, DetectionSet):
                expanded.append(m)
                continue
            i = m.receiver
            k = self._associate(i, m.doppler_hz, m.aoa_deg, m.offset_s, m.aoa_sigma_deg)
            if k is None:
                if not len(m.doppler_hz):
                    continue
                f_t = float(m.doppler_at_t_hz)
                dm = self._doppler_model(i, 0.0) if math.isfinite(f_t) else None
                if dm is not None and any(abs(f - f_t) <= self.same_echo_hz
                                          for f in m.doppler_hz) and \
                        self._distance2(f_t, dm[0], dm[1], self.r_dop) <= self.doppler_chi2:
                    # the echo the gap filler follows is there and its Doppler fits, only its
                    # bearing does not: an array's element phase errors bias every bearing by
                    # degrees, a systematic error no gate on noise allows for. Its Doppler alone.
                    expanded.append(DopplerMeasurement(i, f_t, 1.0, 0.0))
                    # and its bearing as one biased by degrees, not dropped: when it is the
                    # track that is off (a start from AoA, a receiver's first second unseen),
                    # the bearings of a calibrated array are what brings it back
                    if math.isfinite(m.aoa_at_t_deg):
                        sg = self.inconsistent_aoa_sigma_deg
                        expanded.append(AoaMeasurement(
                            i, float(m.aoa_at_t_deg), 0.0,
                            max(sg, m.aoa_sigma_deg) if math.isfinite(m.aoa_sigma_deg) else sg))
                    flags.append(f"{self.links[i].name}:aoa_inconsistent")
                else:
                    flags.append(f"{self.links[i].name}:unassociated")
                continue
            if abs(m.doppler_hz[k] - m.doppler_at_t_hz) <= self.same_echo_hz and \
                    math.isfinite(m.aoa_at_t_deg):
                # the gap filler followed the same echo: its value interpolated to t is the
                # better measurement (no offset to bridge with a constant velocity)
                expanded += [DopplerMeasurement(i, float(m.doppler_at_t_hz), 1.0, 0.0),
                             AoaMeasurement(i, float(m.aoa_at_t_deg), 0.0, m.aoa_sigma_deg)]
            else:
                expanded += [DopplerMeasurement(i, float(m.doppler_hz[k]), 1.0, m.offset_s),
                             AoaMeasurement(i, float(m.aoa_deg[k]), m.offset_s,
                                            m.aoa_sigma_deg)]
        for m in expanded:
            name = self.links[m.receiver].name
            if isinstance(m, DopplerMeasurement) and m.interval_hz is not None:
                if not self._update_interval(m):
                    flags.append(f"{name}:notch_outlier")
            elif isinstance(m, DopplerMeasurement):
                f, w = m.doppler_hz, m.weight
                dm = self._detection_model(m.receiver, m.offset_s, f) \
                    if math.isfinite(f) and w > 0 else None
                if dm is not None and not self._update(dm[0], dm[1], dm[2], self.r_dop / w + dm[3]):
                    flags.append(f"{name}:doppler_outlier")
                if math.isfinite(f) and w >= 1.0 and self.notch_hz > 0:
                    self._taken_detection(m.receiver, t + m.offset_s, f)
            else:
                am = self._aoa_model(m.receiver, m.aoa_deg, m.offset_s, m.sigma_deg)
                if am is not None and not self._update(*am, angle=True):
                    flags.append(f"{name}:aoa_outlier")
        # one flat array per step (half the memory of six objects: offline keeps every step)
        self.hist.append(np.concatenate(([t], xp, Pp.ravel(), self.x, self.P.ravel(), F.ravel())))
        return flags

    @staticmethod
    def rts(hist):
        """RTS over stored steps; returns smoothed [x, y, vx, vy] (len(hist) x 4)."""
        return np.concatenate(list(FusionEKF.rts_backward([np.array(hist)]))[::-1])

    @staticmethod
    def rts_backward(chunks):
        """RTS over stored steps given in chunks of hist rows, the last chunk first (e.g.
        steps.StepLog.chunks_backward(), so that a long record is never in memory at once);
        yields each chunk's smoothed [x, y, vx, vy] (its rows x 4), the last chunk first. A row
        is t, x_pred, P_pred, x_filt, P_filt, F of a d-dimensional state: 1 + 2 d + 3 d^2 wide."""
        after = None   # the first step of the chunk after: x_s, P_s, F, x_pred, P_pred
        for H in chunks:
            n = len(H)
            d = int(round((math.sqrt(12 * H.shape[1] - 8) - 2) / 6))
            a, b, c = 1 + d, 1 + d + d * d, 1 + 2 * d + d * d
            xp_all, Pp_all = H[:, 1:a], H[:, a:b].reshape(n, d, d)
            xs, Ps = H[:, b:c].copy(), H[:, c:c + d * d].reshape(n, d, d).copy()
            F_all = H[:, c + d * d:c + 2 * d * d].reshape(n, d, d)
            for k in range(n - 1, -1, -1):
                if k + 1 < n:
                    xs1, Ps1, Fn, xp, Pp = xs[k + 1], Ps[k + 1], F_all[k + 1], xp_all[k + 1], \
                        Pp_all[k + 1]
                elif after is not None:
                    xs1, Ps1, Fn, xp, Pp = after
                else:
                    continue   # the last step: its filtered state is the smoothed one
                C = Ps[k] @ Fn.T @ np.linalg.inv(Pp)
                xs[k] = xs[k] + C @ (xs1 - xp)
                Ps[k] = Ps[k] + C @ (Ps1 - Pp) @ C.T
            after = (xs[0].copy(), Ps[0].copy(), F_all[0].copy(), xp_all[0].copy(),
                     Pp_all[0].copy())
            yield xs[:, :4]
