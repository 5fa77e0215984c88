# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Doppler gap-filling per receiver: the paper's Steps 1-3 plus a gate.

One estimate per hop from the detection set of that hop (paper, sec. III.B):

* Step 1: start at the first hop with exactly one detection: take it. Beyond
  the paper: real LTE downlinks put weak ghosts of the echo at fixed Doppler
  offsets (the traffic's power envelope repeats every few ms), so a hop may
  never hold exactly one detection; a detection that carries at least
  ``DOMINANT_SHARE`` of the hop's detection power, in two consecutive hops
  and at the same Doppler (within the gate), counts as a lone one for the
  start and for re-acquisition.
* Step 2: one detection: take it. Several (false alarms):
  ``f_j = alpha * f_{j-1} + (1 - alpha) * sum_m p_m f_m`` with ``p_m`` the
  detection's share of the power, ``p_m = |R_m|^2 / sum |R|^2`` (a stronger
  CAF peak is more likely the echo; power rather than magnitude so that one
  clear peak dominates). None (miss, or an invalid hop): linear interpolation
  between the last estimate and the next hop with one detection.
* Step 3: next hop.

Beyond the paper: before counting, detections farther than the gate from the
prediction (last estimate + its recent slope) are rejected, so that a false
alarm far from the track is neither averaged in nor taken as "the" single
detection. The gate widens with the time since the last estimate. If the gate
rejected a lone detection for ``reacquire_hops`` hops in a row and those lone
detections agree with each other, the filler re-acquires on them (the track
really moved; flag ``reacquired``).

The interpolation needs the future: a hop waits at most ``latency_hops`` hops
for the next single detection; past that it is extrapolated (slope of the last
estimates) and flagged ``extrapolated``. ``latency_hops=None``: unbounded
(offline). Hops before the first single detection get that first estimate,
flagged ``extrapolated,before_start``.

Output per hop: a records.Hop (flags: single, averaged, interpolated, extrapolated, gated,
reacquired, before_start, invalid, after_time_backwards, notch (a miss bridged while the
estimate was at the detector's notch: the echo is most likely inside it; between two edges on
the same side, when the echo turned on that side (it went in braking, or the stay is too short
to reach 0 Hz and come back), it is half the notch, the mean of that side, and flagged
notch_one_sided, else 0 Hz, the middle of the notch, the side unknown),
notch_crossing (such a miss between the two edges at about the rate the echo went in: offline
the cubic between the rates it went in and came out at is an estimate, online the straight
line), ghost_rewritten (offline: a hop of a segment that began on
an LTE ghost line while the echo was in the notch, rewritten as a miss in the notch once the
echo emerged), backward (a hop before a gap's end whose lone detection, of the echo's power,
continues back from the estimate that ended the gap: the echo turned faster than the forward
gate grew);
the snapshot of the chosen detection, the strongest one kept, None for a miss) whose ``candidates`` hold every detection of the hop,
for a tracker that associates detections itself (not in the block's PMT message).
"""

import dataclasses
import math

import numpy as np
import pmt
from gnuradio import gr

from .. import detection, grlog
from .records import Candidates, Hop

@dataclasses.dataclass
class _Waiting:
    """A hop inside the gap filler until its estimate is final: its finite detections'
    Doppler (f), |R| (mag) and snapshots, and its flags so far."""

    time_s: float
    hop_index: int
    f: np.ndarray
    mag: np.ndarray
    snaps: object
    flags: list
    count: int
    # the hop's highest CAF peak (the detector's, detected or not): Doppler (Hz) and |R|
    peak_f: float = math.nan
    peak_mag: float = 0.0


# inside the notch a lone detection re-acquires only within 10 dB of the echo's last |R|
# (the LTE frame's ghosts of the echo and the direct path sit 15-25 dB below it)
NOTCH_REACQUIRE_RATIO = 10 ** (-10 / 20)

# time (s) an echo leaving the notch may stay undetected beyond its edge (faded by the
# canceller's slow-echo loss): bounds how far out of the notch it can first be seen
NOTCH_FADE_S = 0.5

# power share p_m of the strongest detection that makes it stand alone (10 dB over the rest)
DOMINANT_SHARE = 0.9

# hops in a row a dominant detection emerging at the notch edge, 10 dB over every detection
# the track has taken, must persist to replace the track (see DopplerGapFiller._emerged)
EMERGE_HOPS = 4

# the span (s) of the last estimates whose quadratic tells how the Doppler went into the notch
# (DopplerGapFiller._stays_on_its_side): long enough that the detections' 0.05-0.1 Hz noise
# leaves its curvature to about 1 Hz/s^2, short against a leg's turn
ENTRY_FIT_S = 1.0

# offline, hops a crossing's misses wait at most for the rate the echo comes out at
EXIT_WAIT_HOPS = 30

# offline, the hops of a track segment (from its start or re-acquisition) younger than this wait
# in the filler: a segment that began on an LTE ghost line while the echo was in the notch is
# rewritten as the notch's when the echo emerges (see DopplerGapFiller._rewrite_ghost_segment)
HOLD_S = 8.0


# Growth (Hz/s) of the forward gate about the prediction, and the rate of an echo leaving the
# notch and of the runs that re-acquire a track (_track_moved, _emerged): a drone's ~3 m/s^2
# moves its Doppler by up to 2 a / lambda ~ 37 Hz/s at 1.85 GHz. Not the physical bound of a
# turn (max_rate_hz_per_s, which bounds the prediction's slope): the prediction follows a turn
# on the estimates' slope, and what the gate allows for is how far the slope changes over the
# hops since the last estimate; a gate growing at the physical bound (~500 Hz/s: 29 Hz a hop)
# takes a false alarm for the echo in a hop the echo is missed. Within NOTCH_FADE_S of the
# notch's edge an echo leaving it is at most 20 Hz beyond it, and the LTE frame's ghost lines at
# +-91, +-98, +-167 Hz are never in reach.
GATE_RATE_HZ_PER_S = 40.0


# a gap bridged along the hops' highest CAF peaks (DopplerGapFiller._peak_path): at least this
# share of its hops hold a peak on the chain, and at most PEAK_SKIP_HOPS in a row do not
PEAK_SHARE = 0.7
PEAK_SKIP_HOPS = 2
# ... of gaps of at least this many hops (across a shorter gap the straight line is off by
# f'' T^2 / 8 < 3 Hz even in a 600 Hz/s^2 turn, and a lone false alarm could make the chain)
PEAK_MIN_HOPS = 4
# ... and each peak is replaced by the quadratic through the chain's peaks (and the estimates
# at its ends) within this many seconds of it: a smeared peak scatters by 3-5 Hz about the
# echo's Doppler, and the peaks of hops within a CAF window (0.5 s) share most of their samples,
# so their scatter averages out only over a window on either side (on the independent 4 s
# S-curve 3.5 -> 1.0 Hz rms; the quadratic's error from the turn's third derivative is smaller)
PEAK_SMOOTH_S = 0.5


def rate_bound_hz_per_s(wavelength_m, baseline_m, max_speed_mps, max_accel_mps2, min_range_m):
    """The largest |df/dt| (Hz/s) of a receiver's echo: f = -(1/lambda) d/dt (R_tx + R_rx)
    and, per leg of range R to a fixed site (unit vector u from it, velocity v, acceleration
    a), d2R/dt2 = a.u + (|v|^2 - (v.u)^2) / R (the second term is the transverse speed's
    turning of u), so |df/dt| <= (2 a_max + v_max^2 / R_rx + v_max^2 / R_tx) / lambda.
    Ranges: neither leg shorter than min_range_m (the target never passes closer to a
    receiver or an illuminator), and R_tx + R_rx >= the baseline (triangle inequality): the
    sum 1/R_rx + 1/R_tx is largest with one leg at min_range_m and the other at
    max(min_range_m, baseline - min_range_m)."""
    if not (wavelength_m > 0 and max_speed_mps >= 0 and max_accel_mps2 >= 0 and min_range_m > 0):
        raise ValueError("rate_bound_hz_per_s: wavelength_m and min_range_m must be positive, "
                         "max_speed_mps and max_accel_mps2 >= 0")
    far = max(min_range_m, float(baseline_m) - min_range_m)
    v2 = float(max_speed_mps) ** 2
    return (2.0 * max_accel_mps2 + v2 / min_range_m + v2 / far) / wavelength_m


def _quadratic_fit(points, t_ref):
    """(value, rate, half the curvature) at t_ref of the quadratic through points [(t, f)],
    or None with fewer than 3 or no time spread."""
    if len(points) < 3:
        return None
    t = np.array([p[0] for p in points]) - t_ref
    if np.ptp(t) <= 0:
        return None
    c2, c1, c0 = np.polyfit(t, np.array([p[1] for p in points]), 2)
    return float(c0), float(c1), float(c2)


class DopplerGapFiller:
    """Plain per-receiver gap filler: ``push(Detections) -> [records.Hop]``.

    alpha: weight of the previous estimate when several detections survive.
    gate_hz: gate half-width one hop after an estimate, Hz.
    max_rate_hz_per_s: the largest |df/dt| of the echo (Hz/s): the bound of the slope the
    prediction takes, and of the echo's steps between hops on a chain (of detections back from
    a gap's end, _backward_chain; of CAF peaks across a gap, _peak_path). The tracker gives
    each receiver its physical bound (rate_bound_hz_per_s); a 4 s S-curve at 10-14 m/s
    reaches 150 Hz/s. The gate grows per second without an estimate, notch exits and
    re-acquisition runs move, at the slower min(GATE_RATE_HZ_PER_S, max_rate_hz_per_s).
    latency_hops: look-ahead bound for interpolation (None: unbounded).
    notch_hz: the detector's notch (its min_doppler_hz: |f| below it is never detected).
    Once the estimate comes within gate_hz of the notch, a miss is what the notch does, not
    a sign that the echo moved: the gate is then also bounded around 0 Hz, growing only at the
    rate the Doppler had going in (plus gate_hz per second), so that the echo is picked up again
    at the notch edge and an LTE ghost tens of Hz away is not; a lone detection far weaker
    than the echo (NOTCH_REACQUIRE_RATIO) does not re-acquire then (0: no notch).
    start_check: optional ``f(time_s, snapshot) -> bool``; before the start, only
    detections it accepts count (the tracker passes the AoA a known start implies,
    so that a stronger walker or car is not taken for the drone).
    Offline (latency_hops None) the hops of a track segment younger than HOLD_S are held: when
    the echo emerges from the notch (_emerged) while the whole segment is still held, the
    segment was a ghost line's and its hops become what the notch says (_rewrite_ghost_segment).
    """

    def __init__(self, receiver="rx", alpha=0.5, gate_hz=4.0, max_rate_hz_per_s=40.0,
                 latency_hops=10, reacquire_hops=10, use_gate=True, start_check=None,
                 notch_hz=0.0, log=None):
        # log: the grlog.BlockLog of the block using this filler (its own named one if None)
        self.log = log or grlog.BlockLog(f"doppler_gapfill {receiver}")
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must be in [0, 1], got {alpha}")
        if not (gate_hz > 0 and math.isfinite(gate_hz)):
            raise ValueError(f"gate_hz must be positive, got {gate_hz}")
        if not (max_rate_hz_per_s >= 0 and math.isfinite(max_rate_hz_per_s)):
            raise ValueError(f"max_rate_hz_per_s must be >= 0, got {max_rate_hz_per_s}")
        if latency_hops is not None and int(latency_hops) < 0:
            raise ValueError(f"latency_hops must be >= 0 or None, got {latency_hops}")
        if int(reacquire_hops) < 1:
            raise ValueError(f"reacquire_hops must be >= 1, got {reacquire_hops}")
        self.receiver = str(receiver)
        self.alpha = float(alpha)
        self.gate_hz = float(gate_hz)
        self.max_rate = float(max_rate_hz_per_s)
        # the gate's growth, notch exits and re-acquisition runs (GATE_RATE_HZ_PER_S)
        self.gate_rate = min(GATE_RATE_HZ_PER_S, self.max_rate)
        self.latency_hops = None if latency_hops is None else int(latency_hops)
        self.reacquire_hops = int(reacquire_hops)
        self.use_gate = bool(use_gate)
        if not (notch_hz >= 0 and math.isfinite(notch_hz)):
            raise ValueError(f"notch_hz must be >= 0, got {notch_hz}")
        self.notch_hz = float(notch_hz)
        self.start_check = start_check
        self._history = []      # (time_s, doppler_hz) of the recent estimates
        self._pending = []      # hops waiting for the next single detection
        self._prestart = []     # hops before the first single detection
        self._rejected = []     # lone gated detections in a row: (time, f)
        self._last_mag = 0.0    # |R| of the last estimate's detection
        self._last_detected = False   # whether the last estimate is a detection's
        self._dominant = None   # (time, f) of the last hop's dominant detection
        self._peak_mag = 0.0    # strongest |R| the track has taken since its (re)start
        self._emerging = []     # (time, f) of a stronger echo out of the notch, in a row
        self._emerged_run = []  # the _emerging run that made the last re-acquisition
        self._held = []         # offline: output hops of the current segment (HOLD_S)
        self._segment_t = None  # time of the current segment's first estimate
        self._segment_from = None   # index in _held of the segment's first hop (None: released)
        self._crossing_wait = None   # offline: a crossing's misses waiting for its exit rate
        self._after = []        # the hops after them, held in order meanwhile
        self._started = False
        self._last_time = -math.inf
        self._backwards_flag = False
        self.num_backwards = 0
        self.num_dropped = 0
        self.eos = False

    # -- prediction and gate -------------------------------------------------
    def _slope(self):
        h = self._history
        if len(h) < 2:
            return 0.0
        (t0, f0), (t1, f1) = h[max(0, len(h) - 5)], h[-1]
        s = (f1 - f0) / (t1 - t0) if t1 > t0 else 0.0
        # min/max, not np.clip: a scalar through numpy's dispatch cost 14 % of the tracker
        return float(min(max(s, -self.max_rate), self.max_rate))

    def _predict(self, t):
        t1, f1 = self._history[-1]
        return f1 + self._slope() * (t - t1)

    def _gate(self, t, freqs, mags=None):
        """Indices of the detections freqs (|R| mags) inside the gate around the prediction
        at t."""
        idx = list(range(len(freqs)))
        if not self.use_gate or not self._history:
            return idx, False
        t1, f1 = self._history[-1]
        dt = max(0.0, t - t1)
        width = self.gate_hz + self.gate_rate * dt
        pred = self._predict(t)
        keep = [i for i in idx if abs(freqs[i] - pred) <= width]
        # the echo's power less 10 dB: below it a peak is a ghost, residue or sidelobe
        floor = self._last_mag * NOTCH_REACQUIRE_RATIO \
            if mags is not None and self._last_mag > 0 else None
        if self._in_notch():
            # the echo went into the notch: it comes out at its edge, at the rate it went in,
            # and is detected again within NOTCH_FADE_S of the edge (the canceller fades a slow
            # echo) at most GATE_RATE_HZ_PER_S beyond it, however long it stayed inside (the
            # LTE frame's ghost lines at +-91, +-98, +-167 Hz are never within reach)
            edge = self.notch_hz + self.gate_hz + min((abs(self._slope()) + self.gate_hz) * dt,
                                                      self.gate_rate * NOTCH_FADE_S)
            keep = [i for i in keep if abs(freqs[i]) <= edge]
            if floor is not None:
                # and at about the power it went in with (the canceller's loss outside the
                # notch is small): a peak 10 dB weaker next to the notch edge is its residue
                # or a sidelobe, not the echo
                keep = [i for i in keep if mags[i] >= floor]
        if keep and floor is not None:
            # only peaks 10 dB below the echo inside, one of the echo's power beyond: that is
            # the echo, turning faster than the gate grows (near a receiver), and the weak
            # ones a ghost or sidelobe; the hop is a miss (the gap's end takes the echo back)
            if all(mags[i] < floor for i in keep) and \
                    any(mags[i] >= floor for i in idx if i not in keep):
                keep = []
        return keep, len(keep) < len(idx)

    # -- input ----------------------------------------------------------------
    def push(self, det):
        """Feed one hop's :class:`detection.Detections`; returns the hops now final."""
        if "eos" in det.flags and not det.valid and not len(det.doppler_hz):
            return self.flush()      # the detector's closing message, not a hop
        t = float(det.time_s)
        if not math.isfinite(t) or t <= self._last_time:
            self.num_backwards += 1
            self._backwards_flag = True
            self.log.warning("%s: detections at time %.6f s not after %.6f s: ignored",
                             self.receiver, t, self._last_time, key="time not increasing")
            return []
        self._last_time = t
        f = np.asarray(det.doppler_hz, float)
        mag = np.asarray(det.magnitude, float)
        if len(mag) != len(f):
            mag = np.ones(len(f))
        ok = np.isfinite(f) & np.isfinite(mag)
        snaps = det.snapshots if det.snapshots.shape[0] == len(f) else None
        hop = _Waiting(t, int(det.hop_index),
                       f[ok] if det.valid else np.zeros(0),
                       np.maximum(mag[ok], 0.0) if det.valid else np.zeros(0),
                       (snaps[ok] if snaps is not None else None) if det.valid else None,
                       [], int(ok.sum()) if det.valid else 0)
        if det.valid and math.isfinite(det.baseline_doppler_hz):
            hop.peak_f = float(det.baseline_doppler_hz)
            hop.peak_mag = float(det.baseline_magnitude)
        if not det.valid:
            hop.flags.append("invalid")
        if self._backwards_flag:
            hop.flags.append("after_time_backwards")
            self._backwards_flag = False
        out = self._hold(self._after_crossing(self._process(hop)))
        if "eos" in det.flags:
            out += self.flush()
        return out

    def _hold(self, hops):
        """Offline: the segment's hops wait while it is younger than HOLD_S; returns the hops
        released now."""
        if self.latency_hops is not None:
            return hops
        self._held += hops
        if self._held and self._segment_t is not None and \
                self._held[-1].time_s - self._segment_t < HOLD_S:
            return []
        self._segment_from = None
        out, self._held = self._held, []
        return out

    def flush(self):
        """End of stream: resolve everything still waiting (extrapolated)."""
        self.eos = True
        out, self._held = self._held, []
        out += self._after_crossing([], final=True)
        # the record ends in a gap: its misses on the chain of peaks, if there is one
        path = {} if self._in_notch() else self._peak_path(None, None)
        for k, hop in enumerate(self._pending):
            if k in path and not self._classify(hop)[0]:
                out.append(self._emit(hop, path[k], ["peak"]))
            else:
                out.append(self._extrapolate(hop))
        self._pending = []
        if self._prestart:
            self.num_dropped += len(self._prestart)
            self.log.warning("%s: no hop with a single or dominant detection: %d hops dropped",
                             self.receiver, len(self._prestart))
            self._prestart = []
        return out

    # -- the steps --------------------------------------------------------------
    def _lone(self, hop):
        """Index of the detection that stands alone in the hop (the only one, or one with
        DOMINANT_SHARE of the power that the previous hop's dominant one confirms), or None."""
        f, mag = hop.f, hop.mag
        prev, self._dominant = self._dominant, None
        if len(f) == 1:
            return 0
        if len(f) == 0:
            return None
        p = mag ** 2
        i = int(np.argmax(p))
        if not p.sum() > 0 or p[i] < DOMINANT_SHARE * p.sum():
            return None
        self._dominant = (hop.time_s, float(f[i]))
        if prev is not None and abs(f[i] - prev[1]) <= self.gate_hz + self.gate_rate * (
                hop.time_s - prev[0]):
            return i
        return None

    def _emit(self, hop, f, flags, chosen=None):
        snap = None
        mag = 0.0
        self._last_detected = chosen is not None
        if chosen is not None:
            mag = float(hop.mag[chosen])
            self._last_mag = mag
            self._peak_mag = max(self._peak_mag, mag)
            if hop.snaps is not None:
                snap = np.asarray(hop.snaps[chosen])
        if not self._history or hop.time_s > self._history[-1][0]:
            h = self._history
            h.append((hop.time_s, float(f)))
            # the last 8, and those within ENTRY_FIT_S (_stays_on_its_side)
            while len(h) > 8 and h[0][0] < h[-1][0] - ENTRY_FIT_S:
                h.pop(0)
        return Hop(self.receiver, hop.time_s, hop.hop_index, float(f),
                   tuple(hop.flags + flags), hop.count, snap, mag,
                   Candidates(hop.f, hop.snaps, hop.mag))

    def _classify(self, hop):
        """(kept indices, gated?) for a hop: the gate applied to its detections."""
        if self._history:
            return self._gate(hop.time_s, hop.f, hop.mag)
        return list(range(len(hop.f))), False

    def _resolve(self, hop, keep, gated):
        """A hop with at least one kept detection and a previous estimate."""
        extra = ["gated"] if gated else []
        if len(keep) == 1:
            return self._emit(hop, hop.f[keep[0]], ["single"] + extra, keep[0])
        p = hop.mag[keep] ** 2
        p = p / p.sum() if p.sum() > 0 else np.full(len(keep), 1.0 / len(keep))
        prev = self._history[-1][1]
        f = self.alpha * prev + (1.0 - self.alpha) * float(np.dot(p, hop.f[keep]))
        strongest = keep[int(np.argmax(hop.mag[keep]))]
        return self._emit(hop, f, ["averaged"] + extra, strongest)

    def _interpolate_to(self, t_next, f_next, mag_next=None):
        """Resolve the pending hops toward the single detection f_next (|R| mag_next) at
        t_next; the hops just before it whose detections the backward chain takes
        (_backward_chain) are that echo's, and the gap ends at the first of them."""
        acc = self._backward_chain(t_next, f_next, mag_next) if mag_next is not None else {}
        if not acc:
            return self._interpolate_plain(t_next, f_next)
        j = min(acc)
        tail, self._pending = self._pending[j:], self._pending[:j]
        out = self._interpolate_plain(tail[0].time_s, float(tail[0].f[acc[j]])) \
            if self._pending else []
        return out + self._emit_backward(tail, acc, j)

    def _emit_backward(self, tail, acc, j):
        """The hops tail (the pending ones from index j on) with the detections the backward
        chain took for them (acc: {pending index: detection index})."""
        return [self._emit(h, h.f[acc[j + i]], ["single", "backward"], acc[j + i])
                for i, h in enumerate(tail)]

    def _backward_chain(self, t_next, f_next, mag_next):
        """{pending index: detection index} of the pending hops, back from the detection at
        t_next, that hold exactly one detection within the gate of the one after it (the gate
        grown at the gate's rate over the hop: at the physical bound a false alarm in a missed
        hop next to the gap's end joins the chain) and within NOTCH_REACQUIRE_RATIO of its |R|:
        the same echo seen before the gate from the old estimate took it again (a Doppler
        turning faster than the forward gate grows, near a receiver). Contiguous from the end,
        on one side of the notch (an echo crossing it is missed there; a peak on the other
        side is the crossing window's mirror); the LTE ghost lines (15-25 dB down) never
        qualify."""
        acc = {}
        tb, fb = t_next, float(f_next)
        floor = float(mag_next) * NOTCH_REACQUIRE_RATIO
        for idx in range(len(self._pending) - 1, -1, -1):
            hop = self._pending[idx]
            w = self.gate_hz + self.gate_rate * (tb - hop.time_s)
            inside = [k for k in range(len(hop.f)) if abs(hop.f[k] - fb) <= w and
                      hop.mag[k] >= floor and (self.notch_hz <= 0 or hop.f[k] * fb > 0)]
            if len(inside) != 1:
                break
            acc[idx] = inside[0]
            tb, fb = hop.time_s, float(hop.f[inside[0]])
        return acc

    def _interpolate_plain(self, t_next, f_next):
        out = []
        crossing = self._crossing(t_next, f_next)
        # in and out of the notch on the same side: the echo stayed within (0, notch) there,
        # whose mean is half the notch (the straight line between the edges is biased to them)
        one_sided = self._in_notch() and not crossing and f_next * self._history[-1][1] > 0 \
            and abs(f_next) <= self.notch_hz + self.gate_hz
        # ... if it turned on that side (_stays_on_its_side), not through 0 and back (a crossing
        # after which it may sit on the other side): else the side is unknown, |f| < notch,
        # and its middle, 0 Hz, the value
        unknown_side = one_sided and not self._stays_on_its_side(t_next, f_next)
        one_sided = one_sided and not unknown_side
        # a crossing, offline: its misses wait for the rate the echo comes out at and follow
        # the cubic between the rate it went in and that one (_resolve_crossing): an echo
        # slowing down through 0 Hz moves fastest at the edge it went in at, one passing a
        # receiver fastest in the middle, and the straight line between the edges is then off
        # by a good part of the notch; one rate alone (a parabola) bends every symmetric
        # crossing the wrong way. Online, and with detections among the misses: the line
        t_in, f_in = self._history[-1]
        T = t_next - t_in
        if crossing and T > 0 and self.latency_hops is None and self._crossing_wait is None \
                and not any(self._classify(h)[0] for h in self._pending):
            fit = self._entry_fit()
            m = (f_next - f_in) / T
            s_in = m if fit is None or fit[1] * m <= 0 else \
                math.copysign(min(abs(fit[1]), 1.5 * abs(m)), m)
            self._crossing_wait = (list(self._pending), t_in, f_in, s_in, t_next,
                                   float(f_next), [self._classify(h)[1] for h in self._pending])
            self._pending = []
            return []
        path = {} if crossing or self._in_notch() else self._peak_path(t_next, f_next)
        if path:
            anchors = [self._history[-1]] + [(self._pending[k].time_s, f) for k, f in
                                             sorted(path.items())] + [(t_next, f_next)]
            at = np.array([a[0] for a in anchors])
            af = np.array([a[1] for a in anchors])
        for k, hop in enumerate(self._pending):
            keep, gated = self._classify(hop)
            if keep:
                out.append(self._resolve(hop, keep, gated))
                continue
            if path:
                # the undetected echo's own peak, or between the peaks next to it
                on = k in path
                out.append(self._emit(hop, path[k] if on else float(np.interp(hop.time_s, at, af)),
                                      (["peak"] if on else ["interpolated"]) +
                                      (["gated"] if gated else [])))
                continue
            t0, f0 = self._history[-1]
            f = f0 + (f_next - f0) * (hop.time_s - t0) / (t_next - t0)
            if one_sided:
                f = math.copysign(0.5 * self.notch_hz, f_next)
            elif unknown_side:
                f = 0.0
            notch = (["notch"] + (["notch_crossing"] if crossing else []) +
                     (["notch_one_sided"] if one_sided else [])) if self._in_notch() else []
            out.append(self._emit(hop, f, ["interpolated"] + (["gated"] if gated else []) +
                                  notch))
        self._pending = []
        return out

    def _ends_peak_path(self, hop, lone):
        """Whether the lone detection, outside the gate, ends a gap along the chain of CAF
        peaks (_peak_path) from the last estimate: the echo turned faster than the gate grows
        while the CFAR missed it (a tight turn smears it over the CAF window). Within the
        physical bound (max_rate_hz_per_s) of the prediction and of the echo's power."""
        if not self._history or len(self._pending) < PEAK_MIN_HOPS or self._in_notch() or \
                hop.mag[lone] < self._last_mag * NOTCH_REACQUIRE_RATIO:
            return False
        f = float(hop.f[lone])
        dt = hop.time_s - self._history[-1][0]
        if abs(f - self._predict(hop.time_s)) > self.gate_hz + self.max_rate * dt:
            return False
        return bool(self._peak_path(hop.time_s, f))

    def _peak_path(self, t_next, f_next):
        """{pending index: Doppler} of the pending misses whose highest CAF peak continues the echo
        from the last estimate to the detection f_next at t_next: each within the gate (gate_hz +
        max_rate_hz_per_s x the time) of the peak before it on the chain and of f_next (t_next None:
        the record ends in the gap), outside the notch, within NOTCH_REACQUIRE_RATIO of the echo's
        last |R|; kept only when the chain holds PEAK_SHARE of the misses and skips at most
        PEAK_SKIP_HOPS in a row. A tight turn sweeps the echo across many Doppler bins of the CAF
        window (a 4 s S-curve's 150 Hz/s: 75 Hz in 0.5 s) and the CFAR misses it for a second while
        its smeared peak is still the highest; the straight line across such a gap misses the turn's
        curve by 8 Hz. Noise or a ghost's peak lands in a 0.05 s hop's gate 1 time in 8: a chain of
        them over most of the gap does not happen."""
        if not self._history or len(self._pending) < PEAK_MIN_HOPS:
            return {}
        tr, fr = self._history[-1]
        floor = self._last_mag * NOTCH_REACQUIRE_RATIO
        acc, skipped = {}, 0
        for k, hop in enumerate(self._pending):
            p = hop.peak_f
            if math.isfinite(p) and hop.peak_mag >= floor and abs(p) >= self.notch_hz and \
                    abs(p - fr) <= self.gate_hz + self.max_rate * (hop.time_s - tr) and \
                    (t_next is None or
                     abs(p - f_next) <= self.gate_hz + self.max_rate * (t_next - hop.time_s)):
                acc[k] = p
                tr, fr, skipped = hop.time_s, p, 0
                continue
            skipped += 1
            if skipped > PEAK_SKIP_HOPS:
                return {}
        if len(acc) < PEAK_SHARE * len(self._pending):
            return {}
        pts = [self._history[-1]] + [(self._pending[k].time_s, f) for k, f in sorted(acc.items())]
        if t_next is not None:
            pts.append((t_next, float(f_next)))
        out = {}
        for k in acc:
            t = self._pending[k].time_s
            fit = _quadratic_fit([q for q in pts if abs(q[0] - t) <= PEAK_SMOOTH_S], t)
            out[k] = fit[0] if fit is not None else acc[k]
        return out

    def _after_crossing(self, out, final=False):
        """Offline: while a crossing's misses wait for the exit rate (_crossing_wait), the
        hops after them wait too (in order); once the estimates since the exit span
        ENTRY_FIT_S (or EXIT_WAIT_HOPS hops passed, or at the end) the misses are resolved
        (_resolve_crossing) and returned first."""
        if self._crossing_wait is None:
            return out
        self._after += out
        t_next = self._crossing_wait[4]
        since = [t for t, _ in self._history if t >= t_next]
        if not final and (not since or since[-1] - t_next < ENTRY_FIT_S) and \
                len(self._after) < EXIT_WAIT_HOPS and not any("reacquired" in h.flags for h in out):
            return []
        res, self._after = self._resolve_crossing(final) + self._after, []
        return res

    def _resolve_crossing(self, final):
        """The waiting crossing's misses on the cubic between the rate the echo went in at and
        the rate it came out at (the quadratic fits of the estimates before the entry and after
        the exit, ENTRY_FIT_S each; each rate of the crossing's sign, else the mean rate
        across, and at most 1.5 times it: the echo comes out at least at half its mean rate,
        as _crossing has it), within the notch; the straight line when no exit rate is
        known."""
        hops, t_in, f_in, s_in, t_next, f_next, gated = self._crossing_wait
        self._crossing_wait = None
        T = t_next - t_in
        m = (f_next - f_in) / T
        fit = _quadratic_fit([(t, f) for t, f in self._history
                              if t_next <= t <= t_next + ENTRY_FIT_S], t_next)
        s_out = None
        if fit is not None:
            s_out = fit[1]
            s_out = math.copysign(min(abs(s_out), 1.5 * abs(m)), m) if s_out * m > 0 else m
        last_detected = self._last_detected
        out = []
        for hop, g in zip(hops, gated):
            tau = hop.time_s - t_in
            if s_out is None:
                f = f_in + m * tau
            else:
                x = tau / T     # Hermite: the chord plus each end's rate against it
                f = f_in + m * tau + T * ((s_in - m) * x * (1 - x) ** 2 +
                                          (s_out - m) * x * x * (x - 1))
            f = min(max(f, -self.notch_hz), self.notch_hz)
            out.append(self._emit(hop, f, ["interpolated"] + (["gated"] if g else []) +
                                  ["notch", "notch_crossing"]))
        self._last_detected = last_detected
        return out

    def _entry_fit(self):
        """(value, rate, half the curvature) at the last estimate of the quadratic through the
        estimates of the last ENTRY_FIT_S before it, or None with fewer than 3."""
        t_last = self._history[-1][0]
        return _quadratic_fit([(t, f) for t, f in self._history if t >= t_last - ENTRY_FIT_S],
                              t_last)

    def _stays_on_its_side(self, t_next, f_next):
        """Whether an echo that went into the notch and comes out at f_next (t_next) on the
        side it went in turned on that side, not through 0 and back: either the quadratic
        through the last estimates before it (ENTRY_FIT_S; rate s and curvature k at the last
        one) turns before 0 Hz (an echo braking into a hover decays toward 0, f f'' > 0: for an
        exponential approach the vertex is at half the last value), or the stay is too short
        for it to reach 0 and come back at the rate it went in (the parabola that leaves the
        last estimate at rate s and meets f_next at t_next has its vertex on that side; for a
        symmetric stay: T < 4 |f_0| / |s|). An echo going in at a steady or growing rate that
        stays longer crosses 0 (a leg turning across the iso-Doppler line), and coming back out
        on the side it went in says nothing about where it was in between."""
        fit = self._entry_fit()
        if fit is None:
            return False
        h = self._history
        g = math.copysign(1.0, h[-1][1])
        c0, c1, c2 = fit[0] * g, fit[1] * g, fit[2] * g
        s, k = c1, 2.0 * c2      # rate and curvature at the last estimate (toward 0: s < 0)
        if s >= 0:
            return True          # not heading into the notch
        if k > 0 and c0 - s * s / (2.0 * k) > 0.0:
            return True          # slowing down: turns before 0
        T = t_next - h[-1][0]
        if not T > 0:
            return True
        k_stay = 2.0 * (g * f_next - c0 - s * T) / (T * T)
        return k_stay > 0 and c0 - s * s / (2.0 * k_stay) > 0.0

    def _extrapolate(self, hop):
        keep, gated = self._classify(hop)
        if keep:
            return self._resolve(hop, keep, gated)
        return self._emit(hop, self._in_notch_bound(self._predict(hop.time_s)),
                          ["extrapolated"] + (["gated"] if gated else []) +
                          (["notch"] if self._in_notch() else []))

    def _in_notch_bound(self, f):
        """A miss bridged from the notch stays in it: once the estimate is at the notch edge
        the echo is most likely inside (the notch hides it), not beyond on the last slope."""
        if self._in_notch():
            return float(min(max(f, -self.notch_hz), self.notch_hz))
        return f

    def _start(self, hop, f, chosen):
        self._started = True
        self._new_segment(hop.time_s)
        out = []
        for h in self._prestart:
            out.append(self._emit_before(h, f))
        self._prestart = []
        out.append(self._emit(hop, f, ["single"], chosen))
        return out

    def _emit_before(self, h, f):
        return Hop(self.receiver, h.time_s, h.hop_index, float(f),
                   tuple(h.flags + ["extrapolated", "before_start"]), h.count, None, 0.0,
                   Candidates(h.f, h.snaps, h.mag))

    def _process(self, hop):
        if not self._started:
            cand = hop
            if self.start_check is not None and hop.snaps is not None and len(hop.f):
                ok = np.array([bool(self.start_check(hop.time_s, x)) for x in hop.snaps])
                cand = dataclasses.replace(hop, f=hop.f[ok], mag=hop.mag[ok])
                keep_idx = np.flatnonzero(ok)
            lone = self._lone(cand)
            if lone is not None:
                if cand is not hop:
                    lone = int(keep_idx[lone])
                return self._start(hop, hop.f[lone], lone)
            self._prestart.append(hop)
            if self.latency_hops is not None and len(self._prestart) > self.latency_hops:
                self._prestart.pop(0)
                self.num_dropped += 1
            return []
        keep, gated = self._classify(hop)
        lone = self._lone(hop)
        if lone is not None and self._in_notch() and \
                hop.mag[lone] < self._last_mag * NOTCH_REACQUIRE_RATIO:
            lone = None     # far weaker than the echo that went into the notch: a ghost
        if not keep and lone is not None and self._ends_peak_path(hop, lone):
            keep = [lone]
        moved = gated and not keep and lone is not None and self._track_moved(hop, hop.f[lone])
        emerged = not moved and self._emerged(hop, keep, lone)
        if moved or emerged:
            out = []
            # the lone detections that made the move are pending: the new track's, back from it
            acc = self._backward_chain(hop.time_s, hop.f[lone], hop.mag[lone]) if moved else {}
            j = min(acc) if acc else len(self._pending)
            tail, self._pending = self._pending[j:], self._pending[:j]
            while self._pending:
                out.append(self._extrapolate(self._pending.pop(0)))
            if emerged and self._segment_from is not None:
                k = self._segment_from
                out = self._rewrite_ghost_segment(self._held[k:] + out, float(hop.f[lone]))
                del self._held[k:]
            if self.latency_hops is None:   # the old segment's hops: held before the new one's
                self._held += out
                out = []
            self._new_segment(tail[0].time_s if tail else hop.time_s)
            self._history = []
            self._peak_mag = 0.0
            self._rejected = []
            self._emerging = []
            hop.flags.append("reacquired")
            return out + self._emit_backward(tail, acc, j) + \
                [self._emit(hop, hop.f[lone], ["single"], lone)]
        elif keep:
            self._rejected = []
        out = []
        if len(keep) == 1:
            if self._pending:
                out += self._interpolate_to(hop.time_s, hop.f[keep[0]], hop.mag[keep[0]])
            out.append(self._resolve(hop, keep, gated))
            return out
        if len(keep) > 1 and not self._pending:
            return [self._resolve(hop, keep, gated)]
        # a miss, or several detections while earlier hops wait: wait too
        self._pending.append(hop)
        if self.latency_hops is not None:
            while len(self._pending) > self.latency_hops:
                out.append(self._extrapolate(self._pending.pop(0)))
        return out

    def _new_segment(self, t):
        self._segment_t = t
        self._segment_from = len(self._held) if self.latency_hops is None else None

    def _rewrite_ghost_segment(self, hops, f_echo):
        """The hops of a segment that the echo emerging from the notch (at f_echo) showed to be
        an LTE ghost line's: the echo was inside the notch all along until it emerged, so the
        hops become misses bridged in the notch (flags interpolated, notch, ghost_rewritten;
        the middle of the side it came out on, +-notch_hz / 2, as a value), except the hops of
        the emerging run itself, which take its detections (single)."""
        run = {t: f for t, f in self._emerged_run}
        keep = ("invalid", "after_time_backwards")
        out = []
        for h in hops:
            base = tuple(x for x in h.flags if x in keep)
            c = h.candidates
            f = run.get(h.time_s)
            if f is not None and c is not None and len(c.doppler_hz):
                k = int(np.argmin(np.abs(np.asarray(c.doppler_hz) - f)))
                snap = None if c.snapshots is None else np.asarray(c.snapshots[k])
                out.append(dataclasses.replace(h, doppler_hz=float(f), flags=base + ("single",),
                                               snapshot=snap, magnitude=float(c.magnitude[k])))
                continue
            out.append(dataclasses.replace(
                h, doppler_hz=math.copysign(0.5 * self.notch_hz, f_echo), snapshot=None,
                magnitude=0.0, flags=base + ("interpolated", "notch", "ghost_rewritten")))
        return out

    def _crossing(self, t_next, f_next):
        """Whether a gap from the notch edge to f_next is the echo crossing zero: it comes out
        on the other side at about the rate it went in (a hover or a leg along the iso-Doppler
        line stays in the notch far longer, and the straight line between the edges is then
        no estimate of its Doppler)."""
        if not self._in_notch():
            return False
        t0, f0 = self._history[-1]
        rate = abs(f_next - f0) / (t_next - t0) if t_next > t0 else math.inf
        return f0 * f_next < 0 and rate >= 0.5 * abs(self._slope())

    def _in_notch(self):
        """Whether the echo is (most likely) inside the notch: the estimate is within gate_hz
        of it, unless the estimate is a detection clearly out of the notch (beyond its edge by
        half the gate, more than a detection at the edge is biased) moving away from it: the
        echo came out, and its Doppler may already move faster than the notch-edge gate allows
        (a fast zero crossing near a receiver)."""
        if not (self.notch_hz > 0 and self._history):
            return False
        f1 = self._history[-1][1]
        if abs(f1) > self.notch_hz + self.gate_hz:
            return False
        return not (self._last_detected and abs(f1) > self.notch_hz + 0.5 * self.gate_hz
                    and f1 * self._slope() > 0)

    def _emerged(self, hop, keep, lone):
        """Whether the track started on an LTE ghost line while the echo was in the notch: a
        dominant detection outside the gate, first seen at the notch edge (where an echo
        hidden by the notch reappears, NOTCH_FADE_S), 10 dB stronger than anything the track
        ever took (the frame's ghost lines sit 15-25 dB below the echo), and moving at most
        GATE_RATE_HZ_PER_S, for EMERGE_HOPS hops in a row."""
        if self.notch_hz <= 0 or lone is None or lone in keep or \
                hop.mag[lone] * NOTCH_REACQUIRE_RATIO < self._peak_mag:
            self._emerging = []
            return False
        f, t = float(hop.f[lone]), hop.time_s
        if self._emerging:
            tl, fl = self._emerging[-1]
            if abs(f - fl) > self.gate_hz + self.gate_rate * (t - tl):
                self._emerging = []
        if not self._emerging and abs(f) > self.notch_hz + self.gate_hz + \
                self.gate_rate * NOTCH_FADE_S:
            return False
        self._emerging.append((t, f))
        if len(self._emerging) >= EMERGE_HOPS:
            self._emerged_run, self._emerging = self._emerging, []
            return True
        return False

    def _track_moved(self, hop, f):
        """Lone gated detections that agree with each other for a while: re-acquire."""
        f = float(f)
        t = hop.time_s
        if self._rejected:
            tl, fl = self._rejected[-1]
            if abs(f - fl) > self.gate_hz + self.gate_rate * (t - tl):
                self._rejected = []
        self._rejected.append((t, f))
        if len(self._rejected) >= self.reacquire_hops:
            self._rejected = []
            return True
        return False


def fill_all(dets, **kw):
    """Gap-fill a whole list of Detections of one receiver (offline helper)."""
    name = dets[0].receiver if dets else "rx"
    g = DopplerGapFiller(name, **{"latency_hops": None, **kw})
    out = []
    for d in dets:
        out += g.push(d)
    return out + g.flush()


def hop_to_pmt(h):
    """Encode a records.Hop as a PMT dict (the block's output message)."""
    d = pmt.make_dict()
    d = pmt.dict_add(d, pmt.intern("receiver"), pmt.intern(h.receiver))
    d = pmt.dict_add(d, pmt.intern("time_s"), pmt.from_double(h.time_s))
    d = pmt.dict_add(d, pmt.intern("hop_index"), pmt.from_uint64(int(h.hop_index)))
    d = pmt.dict_add(d, pmt.intern("doppler_hz"), pmt.from_double(h.doppler_hz))
    d = pmt.dict_add(d, pmt.intern("flags"), pmt.intern(",".join(h.flags)))
    d = pmt.dict_add(d, pmt.intern("count"), pmt.from_long(int(h.count)))
    d = pmt.dict_add(d, pmt.intern("magnitude"), pmt.from_double(float(h.magnitude)))
    snap = h.snapshot if h.snapshot is not None else np.zeros(0, np.complex64)
    d = pmt.dict_add(d, pmt.intern("snapshot"),
                     pmt.init_c32vector(len(snap), [complex(x) for x in snap]))
    return d


def hop_from_pmt(msg):
    """Decode what :func:`hop_to_pmt` wrote (a records.Hop without candidates)."""
    if not pmt.is_dict(msg):
        raise ValueError("gap-filled Doppler message is not a PMT dict")
    r = lambda k, default: pmt.to_python(pmt.dict_ref(msg, pmt.intern(k), pmt.from_bool(False))) \
        if pmt.dict_has_key(msg, pmt.intern(k)) else default
    snap = np.asarray(r("snapshot", np.zeros(0)), np.complex64)
    return Hop(str(r("receiver", "")), float(r("time_s", math.nan)), int(r("hop_index", 0)),
               float(r("doppler_hz", math.nan)),
               tuple(f for f in str(r("flags", "")).split(",") if f), int(r("count", 0)),
               snap if len(snap) else None, float(r("magnitude", 0.0)))


class doppler_gapfill(gr.basic_block):
    """GR block: message ``detections`` in, one message per hop on ``doppler`` out.

    Each output is the PMT dict of :func:`hop_to_pmt`. A detections message of
    another receiver (when ``receiver`` is set) is ignored with a warning.
    """

    def __init__(self, receiver="", alpha=0.5, gate_hz=4.0, max_rate_hz_per_s=40.0,
                 latency_hops=10, reacquire_hops=10):
        gr.basic_block.__init__(self, name="doppler_gapfill", in_sig=None, out_sig=None)
        self.log = grlog.BlockLog(self)
        lat = None if latency_hops is None or int(latency_hops) < 0 else int(latency_hops)
        self.filler = DopplerGapFiller(receiver or "rx", alpha, gate_hz, max_rate_hz_per_s,
                                       lat, reacquire_hops, log=self.log)
        self._receiver = receiver
        self.num_ignored = 0
        self.message_port_register_in(pmt.intern("detections"))
        self.message_port_register_out(pmt.intern("doppler"))
        self.set_msg_handler(pmt.intern("detections"), self.handle_detections)

    def handle_detections(self, msg):
        try:
            det = detection.from_pmt(msg)
        except ValueError as e:
            self.num_ignored += 1
            self.log.warning("%s", e, key="bad detections message")
            return
        if self._receiver and det.receiver != self._receiver:
            self.num_ignored += 1
            self.log.warning("%s: ignoring detections of %r", self._receiver, det.receiver,
                             key=f"detections of {det.receiver!r} ignored")
            return
        for h in self.filler.push(det):
            self.message_port_pub(pmt.intern("doppler"), hop_to_pmt(h))

    def stop(self):
        self.log.summary()
        return True
