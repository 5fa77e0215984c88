# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The tracking methods, one class each: ``step(t, samples, flags)`` at every grid time (one
records.Sample per receiver), ``finish()`` at the end; rows go out through ``emit``.

* :class:`IntegrationMethod` (``paper`` and ``baseline``): v_k = D_k^-1 f_k integrated from the
  start (integration.py); they differ in the Doppler they are given (gap-filled and smoothed,
  or the highest CAF peak of each hop).
* :class:`AoaMethod` (``aoa``): triangulation of the receivers' AoA at every hop.
* :class:`FusionMethod` (``fusion``): the EKF of fusion.py on every Doppler and AoA, RTS
  smoothed (whole record offline, fixed lag online), so that a wrong start converges.

``emit(t, p, v, doppler_hz, flags) -> (values, held)`` is the engine's row writer: held is True
when it had to replace non-finite values by the previous row's, which then become the state of
the methods that carry one.
"""

import math
import pickle
import tempfile

import numpy as np

from . import integration
from .fusion import FusionEKF
from .links import velocity_from_doppler
from .records import AoaMeasurement, DetectionSet, DopplerMeasurement
from .steps import SmoothedSteps
from .start import (AOA_START_MAX_SIGMA_M, aoa_start_covariance, side_of_position, triangulate_sides,
                    velocity_from_aoa_match)
from ..names import METHODS  # noqa: F401 (the methods' names, in the engine's order)


def _doppler(samples):
    return np.array([s.doppler_hz for s in samples])


class IntegrationMethod:
    """Doppler integrated from the start p at time t (``paper`` and ``baseline``)."""

    def __init__(self, emit, links, p, t, max_cond, integration_rule):
        self.emit, self.links = emit, links
        self.max_cond, self.integration = max_cond, integration_rule
        self.p, self.v, self.t = np.asarray(p, float), None, t
        self.p0_time = None
        self.held = None     # the first row, waiting for the second step's acceleration

    def _out(self, t, p, v, f, flags):
        vals, held = self.emit(t, p, v, f, flags)
        if held:
            self.p, self.v = vals[:2], vals[2:]

    def step(self, t, samples, flags):
        f = _doppler(samples)
        if self.v is None:
            # first velocity: held from the start time to the first window centre;
            # corrected at the second step with the acceleration seen there
            P, V, fl = integration.integrate_doppler([t], f[None, :], self.p, self.t, self.links,
                                                     self.max_cond, self.integration)
            self.p0_time, self.held = self.t, (t, f, flags + fl[0])
            self.p, self.v, self.t = P[0], V[0], t
            return
        pk, vk, fl = integration.step(self.p, self.v, t - self.t, f, self.links, self.max_cond,
                                      self.integration)
        if self.held is not None:
            (t0, f0, fl0), self.held = self.held, None
            acc = (vk - self.v) / (t - t0)
            shift = -0.5 * acc * (t0 - self.p0_time) ** 2
            self._out(t0, self.p + shift, self.v, f0, fl0)
            pk = pk + shift
        self.p, self.v, self.t = pk, vk, t
        self._out(t, pk, vk, f, flags + fl)

    def finish(self):
        if self.held is not None:
            (t0, f0, fl0), self.held = self.held, None
            self._out(t0, self.p, self.v, f0, fl0)


class AoaMethod:
    """Triangulation at every step; sides: each array's side at the start.

    A position farther than max_speed_mps allows from the last one is held (nearly parallel
    rays plus noise can cross far away), at most ``MAX_HELD`` steps in a row."""

    MAX_HELD = 20

    def __init__(self, emit, links, p, t, sides, max_speed_mps):
        self.emit, self.links = emit, links
        self.p, self.t = np.asarray(p, float), t
        self.sides, self.max_speed_mps = sides, max_speed_mps
        self.first = True
        self.num_held = 0

    def step(self, t, samples, flags):
        f = _doppler(samples)
        theta = np.array([s.aoa_deg for s in samples])
        # each array's side is the last position's: the track may cross an axis line
        sides = self.sides if self.first else [side_of_position(self.p, l) for l in self.links]
        p = triangulate_sides(self.links, theta, sides)
        if p is None:
            p = self.p
            flags.append("aoa_failed")
        elif not self.first and self.num_held < self.MAX_HELD and np.linalg.norm(p - self.p) > \
                self.max_speed_mps * (t - self.t) * (1 + self.num_held) + 5.0:
            p = self.p
            self.num_held += 1
            flags.append("aoa_implausible")
        else:
            self.num_held = 0
        v = (p - self.p) / (t - self.t) if t > self.t and not self.first else np.zeros(2)
        self.p, self.t, self.first = p, t, False
        vals, held = self.emit(t, p, v, f, flags)
        if held:
            self.p = vals[:2]

    def finish(self):
        pass


class FusionMethod:
    """The fusion EKF from the start p at time t; lag: fixed-lag smoothing in steps (None:
    offline, the whole record at finish()). With every receiver's nearby detections and an
    array at each, the EKF associates detections itself; else it takes the gap-filled Doppler
    (weight 0 for interpolated or extrapolated ones: its own motion model bridges misses
    better) and AoA; a miss bridged in the detector's notch (hop flag ``notch``) is what the
    notch tells, an interval: |f| < notch_hz, or 0 < +-f < notch_hz when the echo went in and
    came out on one side (``notch_one_sided``); when every receiver is in the notch at once,
    also that interval's mean and spread (0 Hz, notch_hz / sqrt 3: the velocity is then only
    known to lie in a set symmetric about 0; the filler's line for a ``notch_crossing``), and
    for a receiver without an array in the notch for over a CAF window since a detection it
    took, 0 Hz with the notch's spread once per window (the interval's edges, too, are one
    observation per window). A detection that shows the echo beyond the notch
    there (an echo crossing zero faster than the filler's gate follows,
    FusionEKF.outside_notch) is taken instead (row flag ``<receiver>:notch_contradicted``). At
    a short crossing the filler's line is also taken, as a detection, at the step its zero falls
    in (row flag ``<receiver>:crossing_zero``, _at_crossing_zero)."""

    def __init__(self, emit, links, p, t, sides, ekf_args, start_sigma_m, max_cond, lag,
                 max_speed_mps, start_speed_mps, notch_hz=0.0, start_from_aoa=False):
        self.emit, self.links = emit, links
        # a start triangulated from AoA: the EKF starts with the triangulation's covariance
        # (start.aoa_start_covariance, start_sigma_m its floor), not a round sigma
        self.start_from_aoa = bool(start_from_aoa)
        self.notch_hz = float(notch_hz)
        self.p, self.t = np.asarray(p, float), t
        self.sides, self.ekf_args = sides, ekf_args
        self.start_sigma_m, self.max_cond, self.lag = start_sigma_m, max_cond, lag
        self.max_speed_mps, self.start_speed_mps = max_speed_mps, start_speed_mps
        self.pending = []    # online: (t, doppler, flags) of the steps not smoothed yet
        self._reset()
        # offline, two passes (_second_pass): every step's input spilled (pickled) to a
        # temporary file; the second pass's white acceleration per step (m/s^2) and first
        # velocity, from the first pass's smoothed track
        self._inputs = tempfile.TemporaryFile(prefix="bistatic_fusion_steps_") \
            if lag is None and self.TWO_PASS else None
        self._accel = self._accel_t = None
        self._v_first = None

    def _reset(self):
        self.ekf = None
        self.recent = [[] for _ in self.links]   # per receiver (t, f) of the last RATE_SPAN_S
        # per receiver the time of the last detection taken (the filler's or the EKF's)
        self.last_detected_s = [-math.inf] * len(self.links)
        self.last_rate_hz_per_s = [0.0] * len(self.links)   # and its Doppler rate then
        # per receiver the previous step's (t, Doppler) of its sample (a crossing's zero)
        self.prev_sample = [None] * len(self.links)
        # offline: every step until the RTS pass, spilled to a temporary file (steps.py)
        self.record = SmoothedSteps() if self.lag is None else None

    def _start(self, samples, f, associate):
        ekf = FusionEKF(self.links, self.sides, **self.ekf_args)
        if associate:
            # the detections whose AoA points at the start give the first velocity
            v0 = velocity_from_aoa_match(self.p, samples, self.links, self.max_cond,
                                         self.max_speed_mps)
        elif np.all(np.isfinite(f)):
            v0, _, _ = velocity_from_doppler(self.p, f, self.links, None, self.max_cond)
        elif self._v_first is not None:
            # the second pass: the first pass's smoothed velocity there (a receiver not
            # started yet leaves D^-1 f undefined, and an EKF linearised at 0 m/s while the
            # drone flies at 7 locks the error of its first steps in under a small process
            # noise)
            v0 = self._v_first
        else:
            # a receiver not started yet (engine._grid_start): the start's speed sigma says it
            v0 = np.zeros(2)
        # one hop's D^-1 f at the start is only a first guess (D may be ill-conditioned, the
        # drone may be turning): left as open as a start's speed, so that a tight known start
        # does not lock a wrong first velocity into the smoothed track
        v_sigma = self.start_speed_mps
        p_cov = None
        if self.start_from_aoa:
            sig = [s.aoa_sigma_deg if math.isfinite(s.aoa_sigma_deg)
                   else self.ekf_args["aoa_sigma_deg"] for s in samples]
            p_cov = aoa_start_covariance(self.links, self.p, sig, self.start_sigma_m,
                                         AOA_START_MAX_SIGMA_M)
        ekf.start(self.t, self.p, self.start_sigma_m, v0, v_sigma, p_cov)
        if self.record is not None:
            ekf.hist = self.record.hist
        self.ekf = ekf

    # the span over which a receiver's Doppler rate is measured: a few hops, so that the
    # detections' noise (a few hundredths of a Hz) does not become Hz/s
    RATE_SPAN_S = 0.25

    def _rate(self, i, t, f):
        """Receiver i's Doppler rate (Hz/s) over the last RATE_SPAN_S of its samples (the
        gap filler's, so across a gap the line it bridges with)."""
        r = self.recent[i]
        if math.isfinite(f):
            r.append((t, f))
        while len(r) > 1 and r[0][0] < t - self.RATE_SPAN_S - 1e-9:
            r.pop(0)
        if len(r) < 2 or r[-1][0] <= r[0][0]:
            return 0.0
        return (r[-1][1] - r[0][1]) / (r[-1][0] - r[0][0])

    def _in_notch(self, s):
        """Whether a sample is a miss bridged inside the detector's notch; also a miss before
        the receiver's first detection when that came at the notch edge (within two Doppler
        sigmas of it): the echo was not seen because it was coming out of the notch."""
        if not s.filled or self.notch_hz <= 0:
            return False
        if "before_start" in s.flags:
            return abs(s.doppler_hz) <= self.notch_hz + 2.0 * self.ekf_args["doppler_sigma_hz"]
        return "notch" in s.flags or abs(s.doppler_hz) <= self.notch_hz

    def _at_crossing_zero(self, i, t, s):
        """Whether receiver i's Doppler passes 0 Hz between the previous step and t on a short
        notch crossing: its sample s is a notch crossing's (flag notch_crossing: the filler's
        line between the edges) whose line changes sign since the previous step, entered
        within a CAF window, the line crossing the notch within two (a slow drift through 0 Hz,
        a long stay, is not a line). (The line's slope is not compared with the rate the echo
        went in at: the notch slows the edges' detections, and the line between them is
        steeper by up to twice.)"""
        prev = self.prev_sample[i]
        if "notch_crossing" not in s.flags or prev is None or not t > prev[0] or \
                not math.isfinite(self.last_detected_s[i]) or self.ekf.window_s <= 0:
            return False
        f0, f1 = prev[1], float(s.doppler_hz)
        if not (math.isfinite(f0) and math.isfinite(f1) and f0 * f1 <= 0 and f0 != f1) or \
                t - self.last_detected_s[i] > self.ekf.window_s:
            return False
        slope = abs(f1 - f0) / (t - prev[0])
        return slope * self.ekf.window_s >= self.notch_hz

    def step(self, t, samples, flags):
        if self._inputs is not None and self._accel is None:
            pickle.dump((t, samples, list(flags)), self._inputs, pickle.HIGHEST_PROTOCOL)
        f = _doppler(samples)
        associate = all(s.nearby is not None for s in samples) and \
            all(l.estimator is not None for l in self.links)
        if self.ekf is None:
            self._start(samples, f, associate)
        if self._accel is not None:
            # by time, not by step count: a step the first pass did not record keeps its place
            self.ekf.q = float(np.interp(t, self._accel_t, self._accel)) ** 2
        for i, s in enumerate(samples):
            self.ekf.doppler_rate_hz_per_s[i] = self._rate(i, t, s.doppler_hz)
        meas = []
        in_notch = [self._in_notch(s) for s in samples]
        # a miss bridged in the notch that a detection contradicts (FusionEKF.outside_notch):
        # only for an echo that went in fast enough to cross the notch within a CAF window
        # (|rate| window_s >= 2 notch_hz) and within a window of the receiver's last
        # detection taken: such an echo is detected beyond the notch a window later at the
        # latest. An echo that stays inside longer is not seen again at a Doppler the state
        # drifted to (an LTE ghost line or a multipath echo sits there)
        seen_outside = [self.ekf.outside_notch(i, s.nearby.doppler_hz, s.nearby.offset_s, t)
                        if in_notch[i] and s.nearby is not None and
                        t - self.last_detected_s[i] <= self.ekf.window_s and
                        self.last_rate_hz_per_s[i] * self.ekf.window_s >= 2.0 * self.notch_hz
                        else None
                        for i, s in enumerate(samples)]
        for i, s in enumerate(samples):
            if seen_outside[i] is not None or not s.filled:
                self.last_detected_s[i] = t
            if not s.filled:
                self.last_rate_hz_per_s[i] = abs(self.ekf.doppler_rate_hz_per_s[i])
        in_notch = [n and k is None for n, k in zip(in_notch, seen_outside)]
        # every receiver in the notch at once: the velocity is only known to lie in
        # {v : |D v| < notch}, a set symmetric about 0 (a hover, a slow leg, the moment of a
        # turn that crosses zero at every receiver)
        all_in_notch = all(in_notch)
        # this step's hop (s): a notch miss's observations are spread over a window's hops
        hop = t - self.ekf.t if t > self.ekf.t else self.ekf.window_s
        for i, s in enumerate(samples):
            k = seen_outside[i]
            if k is not None:
                # the echo is detected outside the notch (the filler lost a fast crossing)
                n = s.nearby
                meas.append(DopplerMeasurement(i, float(n.doppler_hz[k]), 1.0, n.offset_s))
                if self.links[i].estimator is not None:
                    meas.append(AoaMeasurement(i, float(n.aoa_deg[k]), n.offset_s,
                                               s.aoa_sigma_deg))
                flags.append(f"{self.links[i].name}:notch_contradicted")
                continue
            if in_notch[i]:
                # missed inside the detector's notch: what is known is |f| < notch_hz, or
                # 0 < +-f < notch_hz when it went in and came out on that side (a detection
                # now is a ghost or clutter, not the echo); the EKF widens it by the window's
                # sweep. The line the gap filler bridges a crossing with is no news: it is
                # drawn between detections the EKF has already taken.
                c = self.notch_hz
                if "notch_one_sided" in s.flags:
                    interval = (0.0, c) if s.doppler_hz > 0 else (-c, 0.0)
                else:
                    interval = (-c, c)
                # the misses of the hops within a CAF window are one observation (the
                # windows share most of their samples): taken at every hop with a detection's
                # sigma at the edges, a prediction that hugs the edge (an echo the geometry
                # keeps next to it) would be pushed inside at every hop it pokes out, window_s
                # / hop times what one window tells; its edges' variance is spread over the
                # window's hops instead (R x window_s / hop), as the pseudo-measurement below
                iw = min(hop / self.ekf.window_s, 1.0) if self.ekf.window_s > 0 else 1.0
                meas.append(DopplerMeasurement(i, s.doppler_hz, iw, 0.0, interval))
                if all_in_notch:
                    # the mean and spread of that symmetric set: 0 Hz, notch_hz / sqrt(3); for a
                    # receiver whose echo crosses at about the rate it went in (the velocity
                    # passing through 0 in a reversal makes every receiver's Doppler cross at
                    # once, each on its own line), that line's value is the mean instead
                    w = self.ekf_args["doppler_sigma_hz"] ** 2 * 3.0 / c ** 2
                    mean = s.doppler_hz if "notch_crossing" in s.flags else 0.0
                    meas.append(DopplerMeasurement(i, mean, w, 0.0))
                elif self.links[i].estimator is None and \
                        math.isfinite(self.last_detected_s[i]) and \
                        t - self.last_detected_s[i] > self.ekf.window_s:
                    # a stay of more than a CAF window: nothing else of this receiver (no
                    # array) sees the velocity component its Doppler measures, and the interval
                    # alone is no news while the prediction is inside it, so the white
                    # acceleration lets that component wander for as long as the echo stays
                    # (metres over a few seconds of a slow crossing). Each window's miss is one
                    # independent observation of where f is, spread over the window's hops (variance
                    # x window_s / hop): on a crossing at the rate the echo went in, the line the
                    # gap filler bridges it with, with the notch's spread c^2 / 3; in and out on one
                    # side, the middle of that side, c / 2 +- c^2 / 12; else 0 Hz, c^2 / 3.
                    # Not while the receiver has had no detection taken yet (misses before its
                    # first detection, or a start on an LTE ghost line rewritten as the
                    # notch's): that stay has no entry, only an end, where the echo came out
                    # at the notch edge, and the echo is inside because the geometry keeps it
                    # next to that edge, not anywhere in the notch: 0 Hz once a window would
                    # drag that velocity component to the notch's middle for the whole stay.
                    # The smoother carries the first detection back, under the start's
                    # position and the interval.
                    if "notch_crossing" in s.flags:
                        mean, var = s.doppler_hz, c ** 2 / 3.0
                    elif "notch_one_sided" in s.flags:
                        mean, var = math.copysign(0.5 * c, s.doppler_hz), c ** 2 / 12.0
                    else:
                        mean, var = 0.0, c ** 2 / 3.0
                    var *= max(self.ekf.window_s / hop, 1.0)
                    meas.append(DopplerMeasurement(
                        i, mean, self.ekf_args["doppler_sigma_hz"] ** 2 / var, 0.0))
                if self._at_crossing_zero(i, t, s):
                    # the crossing's zero: the echo went in and comes out at about one rate,
                    # so the edges' detections, moved outward alike by the notch, are
                    # symmetric about the time the Doppler passes 0 Hz, which the line
                    # between them finds (its slope is too steep, its zero is not; measured
                    # 0.00-0.02 s off on the independent s-curves). Taken at the step the
                    # zero falls in (within a hop of it) as the line's value there, known as a
                    # detection: 0 Hz at the zero's own time would need the state's Doppler
                    # a few hundredths of a second back, which a constant velocity misses by
                    # the turn's rate times that (0.3 Hz at 10 Hz/s)
                    meas.append(DopplerMeasurement(i, float(s.doppler_hz), 1.0, 0.0))
                    flags.append(f"{self.links[i].name}:crossing_zero")
                if self.links[i].estimator is not None and not associate:
                    meas.append(AoaMeasurement(i, s.aoa_deg, 0.0))
                continue
            if associate:
                # all of the hop's detections: the EKF takes the one its prediction explains
                # (a walker's or a car's echo is often stronger than the drone's)
                n = s.nearby
                meas.append(DetectionSet(i, n.doppler_hz, n.aoa_deg, n.offset_s, s.doppler_hz,
                                         s.aoa_deg, s.aoa_sigma_deg))
                continue
            meas.append(DopplerMeasurement(i, s.doppler_hz, 0.0 if s.filled else 1.0, 0.0))
            if self.links[i].estimator is not None:
                meas.append(AoaMeasurement(i, s.aoa_deg, 0.0, s.aoa_sigma_deg))
        flags = flags + self.ekf.step(t, meas)
        self.prev_sample = [(t, float(s.doppler_hz)) for s in samples]
        if self.record is not None:
            self.record.append(t, f, flags)
            return
        self.pending.append((t, f, flags))
        if self.lag is not None and len(self.ekf.hist) > self.lag:
            x = FusionEKF.rts(self.ekf.hist)[0]
            t0, f0, fl0 = self.pending.pop(0)
            self.ekf.hist.pop(0)
            self.emit(t0, x[:2], x[2:], f0, fl0)

    # the second pass's white acceleration (offline, _second_pass): at each step the speed
    # change of the first pass's smoothed velocity over ACCEL_SPAN_S either side, the largest
    # within ACCEL_WIDEN_S either side (the first pass's turn is rounded and late by its own
    # smoothing), times ACCEL_GAIN, at least ACCEL_MIN_MPS2 and at most the configured
    # accel_mps2 (on the campaign a cap of 2-4 x accel_mps2 helps the reversals with missed
    # hops but moves a known start with arrays)
    TWO_PASS = True
    ACCEL_SPAN_S = 0.25
    ACCEL_WIDEN_S = 0.5
    ACCEL_GAIN = 1.5
    ACCEL_MIN_MPS2 = 0.3

    def _second_pass(self):
        """Offline: the whole record again, with each step's white acceleration from the
        first pass's smoothed track. One accel_mps2 for the flight is a turn's (3 m/s^2;
        the campaign's straight legs: 0) and lets the smoother move a known start and bend
        the legs wherever the Doppler is weak (the start's first step, a notch, cond(D)
        large); a leg the first pass found straight gets ACCEL_MIN_MPS2."""
        ts, vs = [], []
        for t, _, _, x in self.record.rows(FusionEKF.rts_backward):
            ts.append(t)
            vs.append(x[2:4])
        t, v = np.array(ts), np.array(vs)
        n = len(t)
        dt = float(np.median(np.diff(t))) if n > 1 else 1.0
        h = max(int(round(self.ACCEL_SPAN_S / dt)), 1)
        acc = np.zeros(n)
        if n > 2 * h:
            dv = np.linalg.norm(v[2 * h:] - v[:-2 * h], axis=1) / (t[2 * h:] - t[:-2 * h])
            acc[h:n - h] = dv
            acc[:h], acc[n - h:] = dv[0], dv[-1]
        m = int(round(self.ACCEL_WIDEN_S / dt))
        wide = np.array([acc[max(k - m, 0):k + m + 1].max() for k in range(n)])
        self._accel = np.clip(self.ACCEL_GAIN * wide, self.ACCEL_MIN_MPS2,
                              max(self.ekf_args["accel_mps2"], self.ACCEL_MIN_MPS2))
        self._accel_t = t
        self._v_first = v[0].copy()
        self._reset()
        self._inputs.seek(0)
        while True:
            try:
                t_k, samples, flags = pickle.load(self._inputs)
            except EOFError:
                break
            self.step(t_k, samples, flags)
        self._inputs.close()
        self._inputs = None

    def finish(self):
        if self._inputs is not None and self.record is not None and len(self.record):
            self._second_pass()
        if self.record is not None:
            for t, f, fl, x in self.record.rows(FusionEKF.rts_backward):
                self.emit(t, x[:2], x[2:], f, fl)
            return
        if self.ekf is not None and self.pending:
            xs = FusionEKF.rts(self.ekf.hist)
            for (t, f, fl), x in zip(self.pending, xs[-len(self.pending):]):
                self.emit(t, x[:2], x[2:], f, fl)
            self.pending = []
