#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The fusion method where an echo crosses the canceller's notch in a turn: the detections of
CAF windows reaching into the notch, and the crossing's misses.

The geometry is written here by hand (sites, eNBs, carrier, a turn) and the echo is made from
the exact bistatic path lengths: the surveillance channel is the direct path plus the
reference delayed and turned by the path's phase, -2 pi (|p - tx| + |p - rx|) / lambda, never
the tracker's Doppler model; the detections are what the module's canceller and CAF detector
(C++ blocks) report on it, so the notch's effect on them is the real chain's.
"""

import math

import numpy as np
from gnuradio import blocks, gr, gr_unittest

from gnuradio.bistatic import caf_detector, detection, multicit_canceller
from gnuradio.bistatic.tracking.engine import Tracker

C_MPS = 299792458.0
FS = 50e3
NOTCH_HZ = 2.0

# known-start-M1-02's sites (campaign); in the turn both receivers' echoes sweep through 0 Hz
# at 25-40 Hz/s within 0.1 s of each other
PAIR = [dict(name="rx1", position_m=[0.0, 0.0], illuminator_m=[-124.81, -96.27],
             carrier_hz=1.85e9, num_elements=1, array=None),
        dict(name="rx2", position_m=[-47.52, -25.64], illuminator_m=[-51.29, -261.16],
             carrier_hz=1.85e9, num_elements=1, array=None)]


def _turn_grid():
    """The flight on a 1 ms grid: speed 3.6 m/s, heading 72 deg; around 5.9 s it slows to
    1.2 m/s while turning to 205 deg (known-start-M1-02's reversal-like turn: a slow, tight
    turn, then speeding up again)."""
    t = np.arange(0.0, 9.0 + 1e-9, 1e-3)
    speed = 3.6 - 2.4 * np.exp(-((t - 5.8) / 0.6) ** 2)
    heading = np.radians(72.0 + 133.0 / (1.0 + np.exp(-(t - 5.9) / 0.25)))
    v = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)
    p = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (v[1:] + v[:-1]) * 1e-3, 0)])
    k = int(round(4.5 / 1e-3))
    return t, p - p[k] + np.array([-39.95, 46.54])


TURN_T, TURN_P = _turn_grid()


def turn(t):
    """Position (m) at times t (s) of the flight (_turn_grid), linear between its samples."""
    t = np.asarray(t, float)
    return np.stack([np.interp(t, TURN_T, TURN_P[:, 0]), np.interp(t, TURN_T, TURN_P[:, 1])], -1)


def chain_detections(r, duration_s, seed):
    """The receiver's detections: reference (white noise), surveillance = direct path + the
    echo at a 2-sample delay with the exact path phase, 30 dB below, through the module's
    canceller and CAF detector."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * FS)
    ref = ((rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2)).astype(
        np.complex64)
    t = np.arange(n) / FS
    p = turn(t)
    tx, rx = np.asarray(r["illuminator_m"]), np.asarray(r["position_m"])
    path = np.linalg.norm(p - tx, axis=1) + np.linalg.norm(p - rx, axis=1)
    lam = C_MPS / r["carrier_hz"]
    delayed = np.zeros(n, np.complex64)
    delayed[2:] = ref[:-2]
    noise = ((rng.standard_normal(n) + 1j * rng.standard_normal(n))
             * (10 ** (-40 / 20) / math.sqrt(2)))
    surv = (ref + 10 ** (-30 / 20) * delayed * np.exp(-2j * math.pi * path / lam) + noise).astype(
        np.complex64)
    tb = gr.top_block()
    src_r, src_s = blocks.vector_source_c(ref, False), blocks.vector_source_c(surv, False)
    can = multicit_canceller(FS, 1)
    det = caf_detector(FS, 1, receiver=r["name"], min_doppler_hz=NOTCH_HZ)
    tb.connect(src_r, (can, 0), (det, 0))
    tb.connect(src_s, (can, 1), (det, 1))
    tb.connect(det, blocks.null_sink(gr.sizeof_float * det.doppler_bins()))
    dbg = blocks.message_debug()
    tb.msg_connect(det, "detections", dbg, "store")
    tb.run()
    return [detection.from_pmt(dbg.get_message(i)) for i in range(dbg.num_messages())]


def truth_doppler_hz(r, t, h=1e-3):
    tx, rx = np.asarray(r["illuminator_m"]), np.asarray(r["position_m"])
    path = lambda q: np.linalg.norm(q - tx, axis=-1) + np.linalg.norm(q - rx, axis=-1)
    return -(path(turn(t + h)) - path(turn(t - h))) / (2 * h) / (C_MPS / r["carrier_hz"])


class qa_fusion_crossing(gr_unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.duration_s = 9.0
        cls.dets = sorted(sum((chain_detections(r, cls.duration_s, k + 1)
                               for k, r in enumerate(PAIR)), []), key=lambda d: d.time_s)

    def test_crossing_in_a_turn(self):
        """Both echoes sweep through the notch in the turn (checked here) at 25-40 Hz/s: every
        window holds some of the echo outside the notch, and the detector reports it pinned
        near the edges, 0.5-2.8 Hz outward of the window centre's Doppler (the canceller
        removed the slow part). Taken at face value with a widened sigma (FusionEKF._notch_r
        alone), the fused track lags through the turn and keeps 0.15 m of it; with the
        detector's response to a sweep through the notch inverted (notch_peak_table), p90
        0.03 m."""
        tt = np.arange(0.5, self.duration_s - 0.5, 0.01)
        for r in PAIR:
            f = truth_doppler_hz(r, tt)
            self.assertTrue(np.any(np.diff(np.sign(f)) != 0), r["name"])
            # the chain's detections next to the notch: outward of the truth by 0.5 Hz or more
            out = [(d.doppler_hz[k] - f0) * np.sign(d.doppler_hz[k])
                   for d in self.dets if d.receiver == r["name"]
                   for f0 in [float(truth_doppler_hz(r, np.array(d.time_s)))]
                   for k in range(d.count) if abs(f0) < NOTCH_HZ + 1.0 and
                   abs(d.doppler_hz[k] - f0) < 3.0]
            self.assertGreater(max(out), 0.5, r["name"])
        rows = Tracker(PAIR, "fusion", turn(0.25), initial_time_s=0.25,
                       notch_hz=NOTCH_HZ).run(self.dets)
        ts = np.array([r.time_s for r in rows])
        e = np.linalg.norm(np.array([[r.x_m, r.y_m] for r in rows]) - turn(ts), axis=1)
        ok = (ts > 0.5) & (ts < self.duration_s - 0.5)
        self.assertLess(np.percentile(e[ok], 90), 0.05, (np.percentile(e[ok], 90), e[ok].max()))


if __name__ == "__main__":
    gr_unittest.run(qa_fusion_crossing)
