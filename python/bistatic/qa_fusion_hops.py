#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The fusion method on the special hops of 1-element pairs: what a miss before the first
detection at the notch edge, a gap bridged along the CAF peaks and the record's end tell.

The geometry is written here by hand (sites, eNBs, carriers, straight or curved legs) and the
detections come from the exact bistatic path lengths, -(d/dt)(|p - tx| + |p - rx|) / lambda
by central differences of the flight, never from the tracker's own Doppler model
(links.Link.doppler_rx): a wrong sign or site in that model fails these tests too.
"""

import math

import numpy as np
from gnuradio import gr_unittest

from gnuradio.bistatic.tracking.engine import Tracker
from gnuradio.bistatic.tracking.records import Detections

C_MPS = 299792458.0
HOP_S = 0.05
NOTCH_HZ = 2.0

# real-capture-01's sites (campaign): rx2's echo sits at -1.6 .. -2.0 Hz for the first 2.8 s
PAIR = [dict(name="rx1", position_m=[0.0, 0.0], illuminator_m=[-309.0, 238.7],
             carrier_hz=1.85e9, num_elements=1, array=None),
        dict(name="rx2", position_m=[-6.45, 29.71], illuminator_m=[-29.8, 156.3],
             carrier_hz=1.87e9, num_elements=1, array=None)]


def path_rate_doppler_hz(r, pos, t, h=1e-3):
    """Receiver dict r's Doppler at time t of the flight pos(t): the bistatic path length's
    rate by central differences, over lambda."""
    tx, rx = np.asarray(r["illuminator_m"], float), np.asarray(r["position_m"], float)
    path = lambda q: np.linalg.norm(q - tx) + np.linalg.norm(q - rx)
    return -(path(pos(t + h)) - path(pos(t - h))) / (2 * h) / (C_MPS / r["carrier_hz"])


def detections(rec, pos, t1, sigma_hz=0.03, seed=1, offsets_s=None, peaks=None):
    """One hop every HOP_S from 0 to t1 per receiver (offsets_s: each receiver's hop times
    shifted by that), the path-length Doppler plus N(0, sigma_hz) noise, none where |f| <
    NOTCH_HZ. peaks: {receiver: (t_lo, t_hi, sigma_hz)}: no detection in that span, the hop's
    highest CAF peak there the echo's Doppler plus N(0, sigma_hz) (a smeared peak)."""
    rng = np.random.default_rng(seed)
    out = []
    for r in rec:
        off = (offsets_s or {}).get(r["name"], 0.0)
        for k in range(int(round(t1 / HOP_S))):
            t = k * HOP_S + off
            f = path_rate_doppler_hz(r, pos, t) + rng.normal(0.0, sigma_hz)
            fs = [f] if abs(f) >= NOTCH_HZ else []
            peak_f, peak_mag = (fs[0], 1.0) if fs else (math.nan, 0.0)
            span = (peaks or {}).get(r["name"])
            if span is not None and span[0] <= t <= span[1]:
                fs = []
                peak_f = f + rng.normal(0.0, span[2])
            n = len(fs)
            out.append(Detections(r["name"], t, k, True, (), np.array(fs, float), np.ones(n),
                                  np.full(n, 0.1), np.full(n, 30.0), np.zeros(n, np.int32),
                                  peak_f, peak_mag, np.ones((n, 1), np.complex64)))
    out.sort(key=lambda d: d.time_s)
    return out


def errors_m(rows, pos):
    return np.array([np.linalg.norm(np.array([r.x_m, r.y_m]) - pos(r.time_s)) for r in rows])


class qa_fusion_hops(gr_unittest.TestCase):

    def test_before_start_at_the_notch_edge_is_not_the_notch_middle(self):
        """real-capture-01's geometry by hand, a straight leg at (0.556, 1.477) m/s from the
        known start: rx2's echo is at -1.59 Hz at 0 s and comes out of the 2 Hz notch at
        ~2.8 s (checked here), rx1's is at -8 Hz throughout. The misses before rx2's first
        detection are in the notch, but near the edge it comes out at, where the geometry
        keeps the echo, not anywhere in it: taken once per CAF window as 0 Hz with the notch's
        spread (the stays between detections' pseudo-measurement), they drag rx2's Doppler
        toward 0 and the track 1.5 m off (paper, holding the first detection: 0.17 m);
        without it (the interval alone, the smoother carrying the first detection back)
        0.49 m, as the interval then pushes the prediction, which hugs the edge, inside at
        every hop it pokes out; the edges' variance spread over a CAF window's hops (one
        window's miss is one observation): 0.17 m."""
        v = np.array([0.556, 1.477])
        p0 = np.array([12.56, 48.13])
        pos = lambda t: p0 + v * t
        f2 = [path_rate_doppler_hz(PAIR[1], pos, t) for t in (0.0, 2.7, 2.9)]
        self.assertTrue(-2.0 < f2[0] < -1.5 and -2.0 < f2[1] and f2[2] < -2.0, f2)
        dets = detections(PAIR, pos, 10.0, offsets_s={"rx2": 0.013})
        rows = Tracker(PAIR, "fusion", pos(0.0), initial_time_s=0.0,
                       notch_hz=NOTCH_HZ).run(dets)
        self.assertTrue(any("rx2:before_start" in r.flags for r in rows if r.time_s > 2.5))
        e = errors_m(rows, pos)
        self.assertLess(e.max(), 0.25, e.max())

    def test_start_on_a_ghost_line_rewritten_is_not_the_notch_middle(self):
        """The same leg, with an LTE ghost line at a constant -165 Hz, 25 dB below the echo
        (|R| 0.056 against 1), in every rx2 hop: rx2's gap filler starts on the ghost, and
        once the echo emerges at the notch edge the segment is rewritten as misses in the
        notch (ghost_rewritten). That stay has no entry either (no rx2 detection taken before
        it): with the once-per-window 0 Hz pseudo-measurement the track is 1.82 m off, without
        it 0.02 m."""
        v = np.array([0.556, 1.477])
        p0 = np.array([12.56, 48.13])
        pos = lambda t: p0 + v * t
        dets = []
        for d in detections(PAIR, pos, 12.0, offsets_s={"rx2": 0.013}):
            if d.receiver == "rx2":
                f = np.append(d.doppler_hz, -165.0)
                n = len(f)
                d = Detections("rx2", d.time_s, d.hop_index, True, (), f,
                               np.append(d.magnitude, 0.056), np.full(n, 0.1),
                               np.full(n, 30.0), np.zeros(n, np.int32), float(f[0]), 1.0,
                               np.ones((n, 1), np.complex64))
            dets.append(d)
        rows = Tracker(PAIR, "fusion", pos(0.0), initial_time_s=0.0,
                       notch_hz=NOTCH_HZ).run(dets)
        self.assertTrue(any("rx2:ghost_rewritten" in r.flags for r in rows if r.time_s > 2.0))
        e = errors_m(rows, pos)
        self.assertLess(e.max(), 0.1, e.max())


if __name__ == "__main__":
    gr_unittest.run(qa_fusion_hops)
