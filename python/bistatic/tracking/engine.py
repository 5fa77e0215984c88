# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The tracking engine: every receiver's detections in, one mover's track rows out.

Per receiver, the detections become one Doppler per hop (records.Hop): the gap filler
(gapfill.py) and, for ``paper``, the Doppler smoother (doppler_kalman.py); for ``baseline`` the
highest CAF peak of each hop. The engine adds each hop's AoA (aoa.py), puts every receiver on a
common time grid (one hop apart, from the latest first hop; records.Sample), starts the track
(start.py) and hands each grid step to the method (methods.py), whose rows it writes
(records.TrackRow). Several movers are several engines fed the same detections.
"""

import bisect
import math
from dataclasses import replace

import numpy as np

from .. import grlog
from ..blas import single_threaded_blas
from . import aoa, doppler_kalman, gapfill
from .integration import INTEGRATIONS
from .links import MAX_COND, make_links, point
from .methods import METHODS, AoaMethod, FusionMethod, IntegrationMethod
from .records import Candidates, Hop, Nearby, Sample, TrackRow
from ..scenario import DEFAULT_INITIAL_POSITION_SIGMA_M
from .start import (BIAS_MAX_COS, calibrated_max_cos, correct_angle_deg, fit_bearing_bias,
                    resolve_mirror, side_of_position, start_check)

# stream times beyond this are device time (rx_time: Unix or GPS seconds), not a count from
# the stream's first sample: ~11.6 days, longer than any recording, far below any epoch time
DEVICE_TIME_MIN_S = 1e6
# rows per batch handed to finish()'s on_batch: a few hundred kB of PMT at a time
BATCH_ROWS = 500
# an uncalibrated array's bearing bias is the same on all its hops (its element phases are
# fixed until a retune), and the smoother combines the hops of the whole record as
# independent: a hop's sigma is the bias's times sqrt(the hops in this long, s; about a
# record's length: the campaign's are 15-22 s, the paper's flights 16-48 s; chosen on the
# campaign, docs/results.md)
BIAS_CORRELATION_S = 20.0
# a calibrated array whose echo keeps more than this rms element phase (deg) that no plane wave
# fits (aoa.PhaseErrorMonitor) is taken as uncalibrated (Tracker._miscalibrated): the
# campaign's calibrated arrays keep 0.0-1.7 deg (their calibration's residual, with gain errors
# up to 2 dB and phase errors up to 20 deg), an ideal array of the independent recordings
# miscalibrated by clutter 3.3
MISCALIBRATED_PHASE_DEG = 2.5
# the bias fit of an uncalibrated array searches this many sigmas of the bias its measured
# element phase errors give (aoa.PhaseErrorMonitor)
BIAS_SIGMAS = 3.0


class RowEmitter:
    """Writes the rows of one track; a non-finite value is replaced by the previous row's
    (flag ``nonfinite_held``, never a NaN in a track). With on_batch set, every batch_rows
    rows go to on_batch(rows) as they are written (a long offline track is never held whole)."""

    def __init__(self, names):
        self.names = names
        self.rows = []
        self.last = None     # the last row taken, for the first row of the next batch
        self.time_origin_s = 0.0   # device time of time 0: abs_time_s = time_s + this
        self.on_batch = None
        self.batch_rows = BATCH_ROWS

    def emit(self, t, p, v, f, flags):
        """Append a row; returns (its [x, y, vx, vy], whether values were held)."""
        prev = self.rows[-1] if self.rows else self.last
        vals = np.array([p[0], p[1], v[0], v[1]], float)
        fd = np.asarray(f, float)
        held = not np.all(np.isfinite(vals)) or not np.all(np.isfinite(fd))
        if held:
            flags = list(flags) + ["nonfinite_held"]
            if prev is not None:
                old = np.array([prev.x_m, prev.y_m, prev.vx_mps, prev.vy_mps])
                vals = np.where(np.isfinite(vals), vals, old)
                fd = np.where(np.isfinite(fd), fd, [prev.doppler_hz[n] for n in self.names])
            vals = np.nan_to_num(vals, nan=0.0, posinf=0.0, neginf=0.0)
            fd = np.nan_to_num(fd, nan=0.0, posinf=0.0, neginf=0.0)
        seen = set()
        fl = tuple(x for x in flags if not (x in seen or seen.add(x)))
        self.rows.append(TrackRow(float(t), *map(float, vals),
                                  dict(zip(self.names, map(float, fd))), fl,
                                  float(t) + self.time_origin_s))
        if self.on_batch is not None and len(self.rows) >= self.batch_rows:
            self.on_batch(self.take())
        return vals, held

    def take(self):
        rows, self.rows = self.rows, []
        if rows:
            self.last = rows[-1]
        return rows


class Tracker:
    """Plain tracker: ``push(Detections) -> [TrackRow]``, ``finish() -> [TrackRow]``.

    receivers: config.Receiver records (or dicts, links.py); method: one of METHODS;
    initial_position_m: the known start (None: from AoA) at initial_time_s;
    initial_position_sigma_m: its 1-sigma uncertainty (m; the fusion EKF starts with it, so the
    smoother cannot move a known start further than that); hop_s: the detector's hop (the grid
    step).

    offline=True: nothing comes out until every receiver sent "eos" (or finish()
    is called); then all rows, whole-record smoothing. The steps themselves run as
    the hops arrive (paper's only at the end: it smooths the whole record first).
    offline=False: rows come out as soon as every receiver's Doppler covers them,
    delayed by at most latency_hops (gap-fill look-ahead) + lag_hops (fixed-lag
    smoothing) hops, plus aoa_window_s at the start when AoA is needed (start from AoA, or the
    array sides for the aoa and fusion methods). Offline, the sides and the AoA start use
    the first max(aoa_window_s, mirror_window_s) seconds (so does a known start's fit of the
    arrays' bearing bias, start.fit_bearing_bias: the Doppler integrated from the start
    drifts), and a start from AoA fits the bias on the first bias_window_s: a bias and a start
    offset look alike over a few seconds, the turns of a longer stretch tell them apart.

    Gap filler: alpha, gate_hz, max_rate_hz_per_s, latency_hops, notch_hz (the detector's
    min_doppler_hz; gapfill.DopplerGapFiller). max_rate_hz_per_s None: each receiver's
    physical bound on its echo's |df/dt| (gapfill.rate_bound_hz_per_s) from its wavelength
    and baseline, max_speed_mps, max_accel_mps2 (the target's largest acceleration, m/s^2: a
    bound, not the fusion's process noise accel_mps2) and min_range_m (the target never comes
    closer to a receiver or an illuminator, m); a number: that bound for every receiver.
    Doppler smoother (paper): doppler_sigma_hz, doppler_accel_hz_per_s2.
    Fusion EKF: fusion_doppler_sigma_hz, aoa_sigma_deg, accel_mps2, start_sigma_m (the floor of the
    position sigma of a start from AoA, whose covariance is the triangulation's:
    start.aoa_start_covariance), lag_hops; aoa_bias_sigma_deg, aoa_bias_walk_deg: each array's
    bearing bias, a state of the EKF (its prior sigma, deg, and random walk, deg/sqrt(s);
    fusion.FusionEKF; 0: none); uncalibrated_aoa_sigma_deg: the AoA sigma of the hops
    a receiver's direct-path calibrator marks not calibrated (Detections.array_calibrated
    False: endfire, settling, weak direct path; element phase errors of up to 20 deg bias a
    4-element bearing by degrees, not noise that averages out) until the array's phase
    errors are measured on the echo (aoa.PhaseErrorMonitor, arrays of 3 or more elements);
    then the sigma they imply (_bias_sigma_deg). With the start from AoA, the bearing bias of
    those arrays is fitted from the Doppler and removed (start.fit_bearing_bias).
    Integration: max_cond (links.MAX_COND), integration ("trapezoid" or the paper's "euler").
    aoa_method: "beamscan" or "music". max_speed_mps: a faster jump is implausible;
    start_speed_mps: the speed a start's AoA check allows for (and the fusion EKF's sigma of
    its first velocity). initial_position_sigma_m: the known start's position sigma (scenario target.initial_position_sigma_m). notch_hz: the detector's
    min_doppler_hz (|f| below it is never detected); canceller_cit_s: the multicit canceller's
    sub-CIT (s), which shapes the notch's effect on the detections next to it.
    window_s: the detector's CAF window (s), which places a stream's first sample (time 0,
    see push). log: the grlog.BlockLog to warn through (the tracker block's; a named one if
    None), also that of the gap fillers and AoA estimators. batch_rows: the rows per batch
    that finish() hands to on_batch.
    """

    def __init__(self, receivers, method="fusion", initial_position_m=None, hop_s=0.05,
                 offline=True, initial_time_s=0.0, alpha=0.5, gate_hz=4.0,
                 max_rate_hz_per_s=None, max_accel_mps2=20.0, min_range_m=10.0,
                 latency_hops=10, lag_hops=20,
                 doppler_sigma_hz=0.5, doppler_accel_hz_per_s2=100.0,
                 fusion_doppler_sigma_hz=0.5, aoa_sigma_deg=1.0, accel_mps2=3.0,
                 start_sigma_m=1.0, max_cond=MAX_COND, aoa_window_s=3.0, mirror_window_s=8.0,
                 bias_window_s=30.0,
                 integration="trapezoid", aoa_method="beamscan", max_speed_mps=20.0,
                 start_speed_mps=6.0, initial_position_sigma_m=DEFAULT_INITIAL_POSITION_SIGMA_M,
                 notch_hz=0.0, window_s=0.5, canceller_cit_s=0.25,
                 uncalibrated_aoa_sigma_deg=10.0,
                 aoa_bias_sigma_deg=1.0, aoa_bias_walk_deg=0.05, log=None, batch_rows=BATCH_ROWS):
        single_threaded_blas()  # 4x4 products per hop: BLAS threads cost 30x (blas.py)
        self.log = log or grlog.BlockLog("tracker")
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if not (hop_s > 0 and math.isfinite(hop_s)):
            raise ValueError(f"hop_s must be positive, got {hop_s}")
        if integration not in INTEGRATIONS:
            raise ValueError(f"integration must be 'trapezoid' or 'euler', got {integration!r}")
        if not (max_cond > 1):
            raise ValueError(f"max_cond must be > 1, got {max_cond}")
        if not (aoa_window_s > 0):
            raise ValueError(f"aoa_window_s must be positive, got {aoa_window_s}")
        if int(lag_hops) < 0:
            raise ValueError(f"lag_hops must be >= 0, got {lag_hops}")
        self.links = make_links(receivers, aoa_method, self.log)
        self.names = [l.name for l in self.links]
        self.index = {n: i for i, n in enumerate(self.names)}
        n_arrays = sum(l.estimator is not None for l in self.links)
        self.p_init = None
        if initial_position_m is not None:
            self.p_init = point(initial_position_m, "initial_position_m")
            for l in self.links:
                if np.linalg.norm(self.p_init - l.rx) < 0.1 or np.linalg.norm(self.p_init - l.tx) < 0.1:
                    raise ValueError(f"initial_position_m is at {l.name}'s receiver or illuminator")
        # fusion with a known start runs on Doppler alone without arrays
        if n_arrays < 2 and (self.p_init is None or method == "aoa"):
            raise ValueError(f"method {method!r} without initial_position_m needs AoA: "
                             f"fewer than 2 receivers have an array")
        self.method = method
        self.hop_s = float(hop_s)
        self.offline = bool(offline)
        self.t_init = float(initial_time_s)
        self.max_cond = float(max_cond)
        # offline there is no latency to save: a longer window separates the pairings better
        # the sides and the start (and a known start's bias fit): the Doppler integrated from
        # the start drifts, so not longer than this
        self.start_window_s = float(max(aoa_window_s, mirror_window_s) if offline
                                    else aoa_window_s)
        # a start from AoA waits (offline) for bias_window_s to fit the arrays' bearing bias
        self.aoa_window_s = float(max(self.start_window_s, bias_window_s) if offline
                                  else aoa_window_s)
        self.integration = integration
        self.max_speed_mps = float(max_speed_mps)
        self.start_speed_mps = float(start_speed_mps)
        self.start_sigma_m = float(start_sigma_m)
        if not (initial_position_sigma_m > 0 and math.isfinite(initial_position_sigma_m)):
            raise ValueError(f"initial_position_sigma_m must be positive, got "
                             f"{initial_position_sigma_m}")
        self.initial_position_sigma_m = float(initial_position_sigma_m)
        self.notch_hz = float(notch_hz)
        self.lag = None if offline else int(lag_hops)
        lat = None if offline else int(latency_hops)
        # per receiver, the fastest its echo's Doppler can move (the gate must hold a tight
        # turn's 150 Hz/s; a fixed 40 Hz/s lost a 4 s S-curve's echo)
        self.max_rate_hz_per_s = [
            float(max_rate_hz_per_s) if max_rate_hz_per_s is not None else
            gapfill.rate_bound_hz_per_s(l.wavelength, float(np.linalg.norm(l.tx - l.rx)),
                                        max_speed_mps, max_accel_mps2, min_range_m)
            for l in self.links]
        self.fillers = [gapfill.DopplerGapFiller(
            n, alpha, gate_hz, rate, lat,
            start_check=start_check(l, self.p_init, self.t_init, self.start_speed_mps),
            notch_hz=notch_hz, log=self.log)
            for n, l, rate in zip(self.names, self.links, self.max_rate_hz_per_s)]
        self.smoothers = [doppler_kalman.DopplerSmoother(doppler_sigma_hz, doppler_accel_hz_per_s2,
                                                         self.lag if self.lag is not None else 0)
                          for _ in self.names]
        self._offline_smooth = (doppler_sigma_hz, doppler_accel_hz_per_s2)
        self.need_aoa = method in ("aoa", "fusion") or self.p_init is None
        self.ekf_args = dict(accel_mps2=accel_mps2, doppler_sigma_hz=fusion_doppler_sigma_hz,
                             aoa_sigma_deg=aoa_sigma_deg, notch_hz=notch_hz, window_s=window_s,
                             canceller_cit_s=canceller_cit_s,
                             aoa_bias_sigma_deg=aoa_bias_sigma_deg,
                             aoa_bias_walk_deg=aoa_bias_walk_deg)
        self.uncalibrated_aoa_sigma_deg = float(uncalibrated_aoa_sigma_deg)
        # per receiver, its element phase errors measured on the echo (aoa.PhaseErrorMonitor):
        # the sigma of an uncalibrated array's bearings
        self._phase_monitors = [aoa.PhaseErrorMonitor(l.estimator)
                                if l.estimator is not None and l.estimator.num_elements >= 3
                                else None for l in self.links]
        # per receiver, the times its calibration state changed and the states (bisected by
        # the hops' times: the gap filler hands hops over later than their detections)
        self._cal_times = [[] for _ in self.names]
        self._cal_states = [[] for _ in self.names]
        self._hops = [[] for _ in self.names]     # finalized per-receiver Hops (time order)
        self._times = [[] for _ in self.names]    # their time_s, for bisection
        self._eos = [False] * len(self.names)
        self._baseline_prev = [None] * len(self.names)
        self._grid_t0 = None
        self._first_hop_s = [None] * len(self.names)   # see _grid_start
        self._next_grid = 0
        self._steps = []         # grid steps not yet used (before the start is known)
        self._started = False
        self._start_from_aoa = False
        self._done = False
        self.sides = [1] * len(self.names)
        # per receiver, the cos(theta) offset removed from its bearings (start.fit_bearing_bias,
        # fitted with the start from AoA), and the fit
        self.aoa_cos_offset = [0.0] * len(self.names)
        self.bearing_bias = None
        self.mirror_scores = None
        self.start_m = None
        self._start_t = None
        self.unknown = {}
        self.num_backwards = 0
        self._out = RowEmitter(self.names)
        if int(batch_rows) < 1:
            raise ValueError(f"batch_rows must be >= 1, got {batch_rows}")
        self._out.batch_rows = int(batch_rows)
        self.on_batch = None     # see finish()
        self._method = None      # created at the first step, from the start
        # time 0 (see push): the device time of the earliest receiver's first sample
        self.window_s = float(window_s)
        self.time_origin_s = None
        self._bad_time_base = set()
        self._first_seen = set()
        self._before_origin = []

    # ---- input --------------------------------------------------------------
    def push(self, det):
        """One detections message (records.Detections); returns rows ready now.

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
        self._out.time_origin_s = self.time_origin_s
        self._bad_time_base = set()
        for name, t in starts.items():
            if abs(t - self.time_origin_s) > DEVICE_TIME_MIN_S:
                self._bad_time_base.add(name)
                self.log.error("%s starts %.0f s from the other receivers: one stream has "
                               "device time (rx_time) and another not; its detections are "
                               "ignored", name, t - self.time_origin_s)
        if self.time_origin_s:
            self.log.info("time 0 = device time %.6f s (first sample of the earliest "
                          "receiver)", self.time_origin_s)
        pending, self._before_origin = self._before_origin, []
        rows = []
        for d in pending:
            rows += self._push(self._to_track_time(d))
        return rows

    def _to_track_time(self, det):
        if det.receiver in self._bad_time_base:
            return replace(det, receiver=det.receiver + " (time base)")
        if not self.time_origin_s:
            return det
        return replace(det, time_s=float(det.time_s) - self.time_origin_s)

    def _push(self, det):
        i = self.index.get(det.receiver)
        if i is None:
            self.log.warning("detections of unknown receiver %r ignored (known: %s)",
                             det.receiver, self.names, key=f"unknown receiver {det.receiver!r}")
            self.unknown[det.receiver] = self.unknown.get(det.receiver, 0) + 1
            return []
        if self._eos[i] or self._done:
            return []
        if "warmup" in det.flags:  # the CAF window is still filling: not a measurement at all
            return []
        if det.array_calibrated is not None and (
                not self._cal_states[i] or self._cal_states[i][-1] != det.array_calibrated):
            self._cal_times[i].append(float(det.time_s))
            self._cal_states[i].append(bool(det.array_calibrated))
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
        # work (at the end they would be a serial tail of the run); the rows wait for finish()
        self._advance()
        return [] if self.offline else self._out.take()

    def _baseline_hop(self, i, det):
        if "eos" in det.flags and not det.valid:
            return []
        t = float(det.time_s)
        last = self._hops[i][-1].time_s if self._hops[i] else -math.inf
        if not math.isfinite(t) or t <= last:
            self.num_backwards += 1
            self.log.warning("%s time %.6f s not after %.6f s: ignored", det.receiver, t, last,
                             key="time not increasing")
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
        return [Hop(det.receiver, t, det.hop_index, f, tuple(flags), det.count, snap, 0.0)]

    def _bias_sigma_deg(self, i, t):
        """The sigma (deg) of receiver i's bearing at time t. NaN (the EKF's aoa_sigma_deg)
        for a calibrated array (or one without calibrator): a sigma from each hop's measured
        noise (aoa.BearingNoiseMonitor) loses on both worlds' arrays (docs/results.md), the
        bearings' noise is not what limits the fusion, their bias is;
        when receiver i's calibration was not valid at time t, the sigma its measured element
        phase errors imply (aoa.PhaseErrorMonitor): the bias's standard deviation times
        sqrt(hops in BIAS_CORRELATION_S), at least the EKF's aoa_sigma_deg, as the hops are
        independent to the EKF but share the bias; uncalibrated_aoa_sigma_deg before it is
        measured (or for a 2-element array)."""
        if not self._cal_times[i] or self._calibrated_at(i, t):
            return math.nan
        mon = self._phase_monitors[i]
        b = mon.bias_sigma_deg() if mon is not None else math.nan
        if not math.isfinite(b):
            return self.uncalibrated_aoa_sigma_deg
        n = max(1.0, BIAS_CORRELATION_S / self.hop_s)
        return max(self.ekf_args["aoa_sigma_deg"], math.sqrt(n) * b)

    def _corrected(self, i, theta_deg):
        """Receiver i's angle(s) from its axis with its fitted bearing bias removed."""
        c = self.aoa_cos_offset[i]
        return theta_deg if c == 0.0 else correct_angle_deg(theta_deg, c)

    def _add_hops(self, i, hops):
        l = self.links[i]
        for h in hops:
            th = math.nan
            if self.need_aoa and l.estimator is not None and h.snapshot is not None \
                    and len(h.snapshot) == l.estimator.num_elements:
                raw = l.estimator.estimate(h.snapshot)
                if self._phase_monitors[i] is not None and not h.filled:
                    self._phase_monitors[i].push(h.snapshot, raw)
                th = self._corrected(i, raw)
            h.aoa_sigma_deg = self._bias_sigma_deg(i, h.time_s)
            h.aoa_deg = th
            # fusion associates detections itself: every detection's Doppler and AoA
            c = h.candidates
            if self.method == "fusion" and c is not None:
                ok = l.estimator is not None and c.snapshots is not None and \
                    len(c.snapshots) == len(c.doppler_hz)
                h.candidates = Candidates(
                    np.asarray(c.doppler_hz, float), c.snapshots, np.asarray(c.magnitude, float),
                    self._corrected(i, np.array([l.estimator.estimate(s) for s in c.snapshots])
                                    if ok else np.full(len(c.doppler_hz), math.nan)))
            self._hops[i].append(h)
            self._times[i].append(h.time_s)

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

    def finish(self, on_batch=None):
        """End of all streams (or forced): resolve and return the remaining rows. With
        on_batch (or the attribute on_batch set), the rows go to on_batch(rows) in batches of
        batch_rows as they are made, in time order (the offline track of a long record is
        never held whole), and finish returns []; so do push() calls that end the track."""
        on_batch = on_batch or self.on_batch
        if on_batch is None:
            return self._finish()
        held = self._out.take()   # rows the steps wrote before the end (offline)
        for k in range(0, len(held), self._out.batch_rows):
            on_batch(held[k:k + self._out.batch_rows])
        del held
        self._out.on_batch = on_batch
        try:
            rest = self._finish()
        finally:
            self._out.on_batch = None
        if rest:
            on_batch(rest)
        return []

    def _finish(self):
        if self._done:
            return self._out.take()
        early = []
        if self.time_origin_s is None:  # a receiver never sent anything
            early = self._set_origin()
            if self._done:  # the held messages ended every receiver
                return early + self._out.take()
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
        if self._method is not None:
            self._method.finish()
        self._done = True
        return early + self._out.take()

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
            f, _ = doppler_kalman.smooth([h.time_s for h in hops], [h.doppler_hz for h in hops],
                                         [h.flags for h in hops], *self._offline_smooth)
            for h, fs in zip(hops, f):
                h.doppler_hz = float(fs)
                h.flags = tuple(h.flags) + ("smoothed",)

    def _interp(self, i, t):
        """records.Sample of receiver i at grid time t, or None if not covered; its nearby
        detections are those of the hop within half a hop of t. Before the first hop of a
        receiver that started later than the grid (fusion, _grid_start): a miss without a
        value (NaN, flags before_start and extrapolated: the EKF takes nothing from it)."""
        hops = self._hops[i]
        if hops and hops[0].time_s > t + 1e-9 and self._first_hop_s[i] is not None and \
                t < self._first_hop_s[i] - 1e-9:
            return Sample(math.nan, {"before_start", "extrapolated"}, math.nan)
        if not hops or hops[-1].time_s < t - 1e-9 or hops[0].time_s > t + 1e-9:
            return None
        times = self._times[i]
        j = bisect.bisect_left(times, t - 1e-9)
        if times[j] <= t + 1e-9:
            h = hops[j]
            return Sample(h.doppler_hz, set(h.flags), h.aoa_deg, self._nearby(h, t),
                          h.aoa_sigma_deg)
        a, b = hops[j - 1], hops[j]
        w = (t - a.time_s) / (b.time_s - a.time_s)
        f = (1 - w) * a.doppler_hz + w * b.doppler_hz
        flags = set(a.flags) | set(b.flags)
        near = a if w < 0.5 else b
        close = abs(near.time_s - t) <= 0.5 * self.hop_s
        ta, tb = a.aoa_deg, b.aoa_deg
        if math.isfinite(ta) and math.isfinite(tb) and b.time_s - a.time_s < 2.5 * self.hop_s:
            th = (1 - w) * ta + w * tb
        else:
            th = near.aoa_deg if close else math.nan
        sig = [x for x in (a.aoa_sigma_deg, b.aoa_sigma_deg) if math.isfinite(x)]
        return Sample(f, flags, th, self._nearby(near, t) if close else None,
                      max(sig) if sig else math.nan)

    @staticmethod
    def _nearby(h, t):
        c = h.candidates
        if c is None or c.aoa_deg is None:
            return None
        return Nearby(c.doppler_hz, c.aoa_deg, h.time_s - t, c.magnitude)

    def _grid_start(self):
        """The grid's first time: the latest receiver's first hop; for fusion the earliest
        time on that receiver's hop grid not before the earliest receiver's first hop, so
        that a receiver starting seconds later does not leave the others' first seconds (and
        the known start's time) without measurements: the EKF's white acceleration would
        spread the start over them (1.1 m in 0.75 s at 3 m/s^2), and what the others measure
        meanwhile would be lost. Receivers within a hop of each other start together."""
        first = [h[0].time_s for h in self._hops]
        t0 = max(first)
        if self.method == "fusion":
            t0 -= self.hop_s * math.floor((t0 - min(first)) / self.hop_s + 1e-9)
            self._first_hop_s = first
        return t0

    def _advance(self, final=False):
        if self._grid_t0 is None:
            if not all(self._hops):
                return
            self._grid_t0 = self._grid_start()
        while True:
            t = self._grid_t0 + self._next_grid * self.hop_s
            samples = [self._interp(i, t) for i in range(len(self.names))]
            if any(s is None for s in samples):
                break
            self._next_grid += 1
            self._steps.append((t, samples))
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
            sides = [side_of_position(self.p_init, l) for l in self.links]
            if self.offline and self.method == "fusion" and \
                    sum(l.estimator is not None for l in self.links) >= 2:
                # the arrays' bearing bias, fitted from the Doppler integrated from the known
                # start over the first aoa_window_s, before the EKF takes any of their bearings
                if self._steps_span_s() < self.start_window_s and not force:
                    return
                t, th, F = self._step_arrays()
                self._fit_bearing_bias(t, th, F, sides, self.p_init, known_start=True)
            self.start_m, self._start_t = self.p_init, self.t_init
            self.sides = sides
            self._started = True
            return
        if self._resolve_sides(force):
            self._started = True

    def _resolve_sides(self, force):
        if self._steps_span_s() < self.aoa_window_s and not force:
            return False
        t, th, F = self._step_arrays()
        try:
            sides, start, score, scores = self._resolve_start(t, th, F)
        except ValueError as e:
            if force:
                self.log.warning("%s; no track", e, key="no track")
                self._steps = []
            return False
        start = self._fit_bearing_bias(t, th, F, sides, start)
        self.sides = sides
        self.mirror_scores = scores
        self.log.debug("array sides %s (scores %s)", sides, scores)
        self.start_m, self._start_t = start, float(t[0])
        self._start_from_aoa = True
        return True

    def _steps_span_s(self):
        """The time the held steps span (s; 0 without any)."""
        return self._steps[-1][0] - self._steps[0][0] if self._steps else 0.0

    def _step_arrays(self):
        """The held steps' times (N), and per receiver their AoA and Doppler (N x receivers)."""
        t = np.array([s[0] for s in self._steps])
        th = np.array([[x.aoa_deg for x in s[1]] for s in self._steps])
        F = np.array([[x.doppler_hz for x in s[1]] for s in self._steps])
        return t, th, F

    def _uncalibrated_arrays(self, t=None):
        """The receivers with an array their calibrator did not calibrate at time t (the
        first step's if None), or that have no calibrator."""
        if t is None:
            t = self._steps[0][0] if self._steps else -math.inf
        return [i for i, l in enumerate(self.links) if l.estimator is not None and
                not self._calibrated_at(i, t)]

    def _fit_bearing_bias(self, t, th, F, sides, start, known_start=False):
        """Fit the bearing bias of the arrays whose calibrator did not calibrate them (or of
        every array without a calibrator: start.fit_bearing_bias; known_start: of every
        array, from the Doppler integrated from the start as given, at t_init), remove it from every AoA the
        tracker holds and will compute, and return the start (from AoA: triangulated again
        from the corrected bearings)."""
        uncal = self._uncalibrated_arrays(float(t[0]))
        arrays = [i for i, l in enumerate(self.links) if l.estimator is not None]
        # a known start pins every array's bias (a calibrated one's within what the
        # calibration leaves); a start from AoA absorbs a small one: only the uncalibrated
        free = arrays if known_start else uncal
        limit = [self._uncalibrated_max_cos(i) if i in uncal or i not in arrays
                 else calibrated_max_cos(l) for i, l in enumerate(self.links)]
        fit = fit_bearing_bias(self.links, t, th, F, sides, start, free, self.max_cond, limit,
                               start_time_s=self.t_init if known_start else None)
        self.bearing_bias = fit
        if fit is None or not any(fit.cos_offset):
            return start
        self.aoa_cos_offset = list(fit.cos_offset)
        for l, c in zip(self.links, self.aoa_cos_offset):
            l.cos_offset_removed = float(c)
        self.log.info("bearing bias from the Doppler: cos(theta) offsets %s (%s), misfit "
                      "%.2f -> %.2f m", ", ".join(f"{c:+.4f}" for c in fit.cos_offset),
                      ", ".join(self.names), fit.misfit_zero_m, fit.misfit_m)
        # every angle already computed: the hops' and their candidates' (the steps' nearby
        # detections share those arrays, each corrected once), and the steps' interpolated ones
        angle_arrays = {}
        for i in range(len(self.links)):
            for h in self._hops[i]:
                h.aoa_deg = float(self._corrected(i, h.aoa_deg))
                if h.candidates is not None and h.candidates.aoa_deg is not None:
                    angle_arrays[id(h.candidates.aoa_deg)] = (i, h.candidates.aoa_deg)
        for _, samples in self._steps:
            for i, smp in enumerate(samples):
                smp.aoa_deg = float(self._corrected(i, smp.aoa_deg))
                if smp.nearby is not None and smp.nearby.aoa_deg is not None:
                    angle_arrays[id(smp.nearby.aoa_deg)] = (i, smp.nearby.aoa_deg)
        for i, a in angle_arrays.values():
            a[:] = self._corrected(i, a)
        if known_start:
            return start
        _, thc, _ = self._step_arrays()
        try:
            _, start, _, _ = self._resolve_start(t, thc, F, sides)
        except ValueError:
            pass
        return start

    def _resolve_start(self, t, th, F, sides=None):
        """start.resolve_mirror on the steps of the first start_window_s, or on all of them
        when those do not triangulate (the echo unseen by an array at first)."""
        first = t <= t[0] + self.start_window_s + 1e-9
        try:
            return resolve_mirror(self.links, t[first], th[first], F[first], self.max_cond,
                                  sides)
        except ValueError:
            if first.all():
                raise
            return resolve_mirror(self.links, t, th, F, self.max_cond, sides)

    def _uncalibrated_max_cos(self, i):
        """The largest cos(theta) offset receiver i's uncalibrated array can have: BIAS_SIGMAS
        times the bias sigma of its element phase errors measured on the echo
        (aoa.PhaseErrorMonitor; an aligned array's is hundredths of a degree), at most
        BIAS_MAX_COS (also when not measured)."""
        mon = self._phase_monitors[i]
        b = mon.bias_sigma_deg() if mon is not None else math.nan
        if not math.isfinite(b):
            return BIAS_MAX_COS
        return min(BIAS_MAX_COS, BIAS_SIGMAS * math.radians(b))

    def _calibrated_at(self, i, t):
        """Whether receiver i's calibrator marked its snapshots calibrated at time t (False
        for one without a calibrator: nothing removed its element phases)."""
        times = self._cal_times[i]
        if not times:
            return False
        j = max(bisect.bisect_right(times, t + 1e-9) - 1, 0)
        return self._cal_states[i][j] and not self._miscalibrated(i)

    def _miscalibrated(self, i):
        """Whether receiver i's echo contradicts its calibration: element phases that no plane
        wave fits (aoa.PhaseErrorMonitor, on the calibrated snapshots) beyond
        MISCALIBRATED_PHASE_DEG. The calibrator's gains come from the direct path, and clutter
        within a few samples of it from other directions biases them (the independent M4
        recording: 6.3 deg applied to an ideal element; its echo then shows 3.3 deg rms against
        0.2-0.3 uncalibrated); its bearings are then an uncalibrated array's."""
        mon = self._phase_monitors[i]
        if mon is None:
            return False
        s = mon.phase_sigma_deg()
        return math.isfinite(s) and s > MISCALIBRATED_PHASE_DEG

    # ---- the method, step by step ------------------------------------------------------
    def _row_flags(self, samples):
        fl = []
        for n, s in zip(self.names, samples):
            for f in sorted(s.flags):
                if f not in ("single", "smoothed"):
                    fl.append(f"{n}:{f}")
        return fl

    def _make_method(self):
        emit = self._out.emit
        p, t = self.start_m, self._start_t
        if self.method in ("paper", "baseline"):
            return IntegrationMethod(emit, self.links, p, t, self.max_cond, self.integration)
        if self.method == "aoa":
            return AoaMethod(emit, self.links, p, t, self.sides, self.max_speed_mps)
        sigma = self.start_sigma_m if self._start_from_aoa else self.initial_position_sigma_m
        return FusionMethod(emit, self.links, p, t, self.sides, self.ekf_args, sigma,
                            self.max_cond, self.lag, self.max_speed_mps, self.start_speed_mps,
                            self.notch_hz, self._start_from_aoa)

    def _run_steps(self):
        steps, self._steps = self._steps, []
        for t, samples in steps:
            flags = self._row_flags(samples)
            if self._method is None:
                self._method = self._make_method()
                if self._start_from_aoa:
                    flags.append("start_from_aoa")
            self._method.step(t, samples, flags)
