#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Gap-filling: the paper's Steps 1-3 with known answers, the gate, the look-ahead bound."""

import time

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest


from gnuradio.bistatic import detection
from gnuradio.bistatic.tracking import gapfill

# the package exports the block class `tracker`, which hides the module of that name
from gnuradio.bistatic import geometry
from gnuradio.bistatic.qa_fixtures import preset_receivers, preset_trajectory, synthesize_detections
from gnuradio.bistatic.tracking.links import make_links


def det(t, f, mag=None, valid=True, rx="rx1", k=0, flags=()):
    f = np.asarray(f, float)
    mag = np.ones(len(f)) if mag is None else np.asarray(mag, float)
    return detection.Detections(rx, t, k, valid, flags, f, mag, np.ones(len(f)), np.ones(len(f)),
                                np.zeros(len(f), np.int32), float(f[0]) if len(f) else np.nan, 1.0,
                                np.ones((len(f), 2), np.complex64))


def run(filler, seq):
    out = []
    for k, (f, mag) in enumerate(seq):
        out += filler.push(det(0.05 * k, f, mag, k=k))
    return out + filler.flush()


def through_notch(truth, notch_hz=2.0):
    """The offline filler's hops for an echo at Doppler truth (Hz per 0.05 s hop), one
    detection per hop outside the notch |f| < notch_hz, none inside."""
    seq = [([f], None) if abs(f) >= notch_hz else ([], None) for f in truth]
    out = run(gapfill.DopplerGapFiller(notch_hz=notch_hz, latency_hops=None), seq)
    assert len(out) == len(seq), (len(out), len(seq))
    return out


# a hand geometry, independent of the tracker's Doppler model: an eNB 300 m behind a receiver
# at the origin, a target flying a circle of 8 m radius at 11 m/s (15 m/s^2) 40 m in front
C_MPS = 299792458.0
TURN_LAMBDA_M = C_MPS / 1.85e9
TURN_TX, TURN_RX = np.array([-300.0, 0.0]), np.array([0.0, 0.0])


def turn_doppler_hz(t, radius_m=8.0, speed_mps=11.0, centre=(0.0, 40.0)):
    """-(1/lambda) d/dt of the exact bistatic path length |p - tx| + |p - rx| (central
    differences) on the circle: rates up to 146 Hz/s."""
    def path(tt):
        th = speed_mps / radius_m * tt
        p = np.stack([centre[0] + radius_m * np.cos(th), centre[1] + radius_m * np.sin(th)], -1)
        return np.linalg.norm(p - TURN_TX, axis=-1) + np.linalg.norm(p - TURN_RX, axis=-1)
    h = 1e-4
    return -(path(t + h) - path(t - h)) / (2 * h) / TURN_LAMBDA_M


def det_peak(t, f, k, peak_f, peak_mag, mag=1.0):
    """Detections at t: the detections f (|R| mag each) and the CAF's highest peak."""
    f = np.asarray(f, float)
    n = len(f)
    return detection.Detections("rx1", t, k, True, (), f, np.full(n, mag), np.ones(n), np.ones(n),
                                np.zeros(n, np.int32), float(peak_f), float(peak_mag),
                                np.ones((n, 2), np.complex64))


class qa_gapfill(gr_unittest.TestCase):

    def test_rate_bound_from_geometry(self):
        """(2 a + v^2 / R_min + v^2 / (L - R_min)) / lambda: 20 m/s^2, 20 m/s, 10 m to a
        300 m baseline at 1.85 GHz: (40 + 40 + 400 / 290) / 0.16205 = 502 Hz/s; a short
        baseline takes both legs at the minimum range."""
        lam = TURN_LAMBDA_M
        self.assertAlmostEqual(gapfill.rate_bound_hz_per_s(lam, 300.0, 20.0, 20.0, 10.0),
                               (40.0 + 40.0 + 400.0 / 290.0) / lam, places=6)
        self.assertAlmostEqual(gapfill.rate_bound_hz_per_s(lam, 15.0, 20.0, 20.0, 10.0),
                               (40.0 + 80.0) / lam, places=6)
        # the hand turn's Doppler rate stays under the bound of its own speed and acceleration
        t = np.arange(0.0, 10.0, 0.001)
        rate = np.abs(np.gradient(turn_doppler_hz(t), t))
        a = 11.0 ** 2 / 8.0
        self.assertLess(rate.max(), gapfill.rate_bound_hz_per_s(lam, 300.0, 11.0, a, 32.0))
        self.assertGreater(rate.max(), 140.0)
        with self.assertRaises(ValueError):
            gapfill.rate_bound_hz_per_s(lam, 300.0, 20.0, 20.0, 0.0)

    def test_tracker_gives_each_receiver_its_bound(self):
        """The engine's fillers take each receiver's bound from its wavelength and baseline
        (max_speed_mps 20, max_accel_mps2 20, min_range_m 10 by default); a number given
        instead is every receiver's."""
        from gnuradio.bistatic.tracking.engine import Tracker
        rec = preset_receivers(1)
        for r in rec:
            r["array"] = None
        trk = Tracker(rec, "paper", [10.0, 30.0])
        for r, fl in zip(rec, trk.fillers):
            lam = C_MPS / r["carrier_hz"]
            L = float(np.linalg.norm(np.subtract(r["illuminator_m"], r["position_m"])))
            want = (2 * 20.0 + 400.0 / 10.0 + 400.0 / max(10.0, L - 10.0)) / lam
            self.assertAlmostEqual(fl.max_rate, want, places=6)
        trk = Tracker(rec, "paper", [10.0, 30.0], max_rate_hz_per_s=40.0, max_accel_mps2=3.0)
        self.assertEqual([fl.max_rate for fl in trk.fillers], [40.0, 40.0])

    def test_fast_turn_followed_at_its_physical_rate(self):
        """The hand turn (Doppler rates up to 146 Hz/s) with two of every six hops missed:
        the prediction's slope bounded by the physical rate follows it, every hop within
        1 Hz of the truth and no detection gated. A 40 Hz/s bound (3 m/s^2) lags the turn,
        gates the echo out and is off by tens of Hz."""
        t = 0.05 * np.arange(100)
        f = turn_doppler_hz(t)
        bound = gapfill.rate_bound_hz_per_s(TURN_LAMBDA_M, 300.0, 20.0, 20.0, 10.0)
        for rate, ok in ((bound, True), (40.0, False)):
            g = gapfill.DopplerGapFiller(max_rate_hz_per_s=rate, latency_hops=None)
            out = []
            for k in range(len(t)):
                out += g.push(det(t[k], [] if k % 6 in (4, 5) else [f[k]], k=k))
            out += g.flush()
            self.assertEqual(len(out), len(t))
            err = np.abs(np.array([h.doppler_hz for h in out]) - f)
            if ok:
                self.assertLess(err.max(), 1.0)
                self.assertFalse(any("gated" in h.flags for h in out))
            else:
                self.assertGreater(err.max(), 20.0)

    def test_gap_bridged_along_the_caf_peaks(self):
        """The hand turn with the CFAR missing 1.2 s (24 hops) in its middle while the
        smeared echo is still the CAF's highest peak (its Doppler scattered by 3 Hz, |R| 0.6
        of the detections'): the gap follows the peaks (flag peak), every hop within 2.5 Hz
        of the truth. Peaks of noise instead (anywhere in +-250 Hz) are never taken: the gap
        is bridged as before (the echo is lost across the turn, 30 Hz off and more)."""
        rng = np.random.default_rng(3)
        t = 0.05 * np.arange(80)
        f = turn_doppler_hz(t)
        gap = range(30, 54)
        noise = 3.0 * rng.normal(size=len(t))
        for echo_peaks in (True, False):
            g = gapfill.DopplerGapFiller(max_rate_hz_per_s=gapfill.rate_bound_hz_per_s(
                TURN_LAMBDA_M, 300.0, 20.0, 20.0, 10.0), latency_hops=None)
            out = []
            for k in range(len(t)):
                if k in gap:
                    pk = f[k] + noise[k] if echo_peaks else rng.uniform(-250.0, 250.0)
                    out += g.push(det_peak(t[k], [], k, pk, 0.6))
                else:
                    out += g.push(det_peak(t[k], [f[k]], k, f[k], 1.0))
            out += g.flush()
            self.assertEqual(len(out), len(t))
            got = np.array([h.doppler_hz for h in out])
            if echo_peaks:
                self.assertTrue(all("peak" in out[k].flags for k in gap))
                self.assertLess(np.abs(got - f).max(), 2.5)
            else:
                self.assertFalse(any("peak" in out[k].flags for k in gap))
                self.assertGreater(np.abs(got - f).max(), 30.0)

    def test_record_ending_in_a_gap_follows_the_peaks(self):
        """The record ends while the CFAR misses the turn: the misses follow the chain of
        peaks to the end (flag peak), not the last slope extrapolated."""
        t = 0.05 * np.arange(60)
        f = turn_doppler_hz(t)
        g = gapfill.DopplerGapFiller(max_rate_hz_per_s=gapfill.rate_bound_hz_per_s(
            TURN_LAMBDA_M, 300.0, 20.0, 20.0, 10.0), latency_hops=None)
        out = []
        for k in range(len(t)):
            out += g.push(det_peak(t[k], [f[k]] if k < 30 else [], k, f[k], 1.0 if k < 30 else 0.6))
        out += g.flush()
        self.assertTrue(all("peak" in h.flags for h in out[30:]))
        self.assertLess(np.abs(np.array([h.doppler_hz for h in out]) - f).max(), 1.0)

    def test_single_detection_taken(self):
        out = run(gapfill.DopplerGapFiller(), [([10.0], None), ([10.5], None), ([11.0], None)])
        self.assertEqual([h.doppler_hz for h in out], [10.0, 10.5, 11.0])
        self.assertTrue(all("single" in h.flags for h in out))

    def test_false_alarm_weighted_average(self):
        # prev 10; detections 11 (|R| 2) and 13 (|R| 1): p = 4/5, 1/5 -> 11.4;
        # alpha 0.5 -> 0.5*10 + 0.5*11.4 = 10.7
        g = gapfill.DopplerGapFiller(alpha=0.5, gate_hz=10.0)
        out = run(g, [([10.0], None), ([11.0, 13.0], [2.0, 1.0])])
        self.assertAlmostEqual(out[1].doppler_hz, 10.7, places=9)
        self.assertIn("averaged", out[1].flags)
        g = gapfill.DopplerGapFiller(alpha=0.2, gate_hz=10.0)
        out = run(g, [([10.0], None), ([11.0, 13.0], [1.0, 1.0])])
        self.assertAlmostEqual(out[1].doppler_hz, 0.2 * 10 + 0.8 * 12.0, places=9)

    def test_starts_on_dominant_echo_among_lte_ghosts(self):
        # a real downlink's ghosts of the echo (-167, +100, +200 Hz, 20 dB down) in every hop:
        # no hop has exactly one detection, yet the filler starts and follows the echo
        seq = [([-178.0 - 0.1 * k, -11.0 - 0.1 * k, 89.0 - 0.1 * k, 189.0 - 0.1 * k],
                [0.1, 1.0, 0.1, 0.1]) for k in range(20)]
        out = run(gapfill.DopplerGapFiller(gate_hz=4.0), seq)
        self.assertEqual(len(out), 20)
        np.testing.assert_allclose([h.doppler_hz for h in out[1:]],
                                   [-11.0 - 0.1 * k for k in range(1, 20)], atol=1e-9)
        self.assertIn("before_start", out[0].flags)
        # two comparable peaks never start it (which one is the echo is unknown)
        g = gapfill.DopplerGapFiller(gate_hz=4.0)
        self.assertEqual(run(g, [([-11.0, 40.0], [1.0, 0.8])] * 10), [])
        self.assertEqual(g.num_dropped, 10)
        # a dominant peak that jumps from hop to hop is not confirmed
        g = gapfill.DopplerGapFiller(gate_hz=4.0)
        self.assertEqual(run(g, [([-11.0 + 30 * (k % 2), 90.0], [1.0, 0.1]) for k in range(6)]), [])

    def test_miss_interpolated_between_neighbours(self):
        out = run(gapfill.DopplerGapFiller(gate_hz=10.0),
                  [([10.0], None), ([], None), ([], None), ([16.0], None)])
        self.assertEqual(len(out), 4)
        np.testing.assert_allclose([h.doppler_hz for h in out], [10, 12, 14, 16], atol=1e-9)
        self.assertIn("interpolated", out[1].flags)
        self.assertIsNone(out[1].snapshot)

    def test_invalid_hop_is_a_miss(self):
        g = gapfill.DopplerGapFiller(gate_hz=10.0)
        out = g.push(det(0.0, [10.0]))
        out += g.push(det(0.05, [99.0], valid=False, k=1))
        out += g.push(det(0.10, [12.0], k=2))
        self.assertAlmostEqual(out[1].doppler_hz, 11.0)
        self.assertIn("invalid", out[1].flags)
        self.assertIn("interpolated", out[1].flags)

    def test_step1_starts_at_first_single(self):
        out = run(gapfill.DopplerGapFiller(), [([], None), ([5.0, 30.0], None), ([7.0], None),
                                               ([7.5], None)])
        self.assertEqual(len(out), 4)
        self.assertEqual(out[0].doppler_hz, 7.0)
        self.assertIn("before_start", out[1].flags)
        self.assertEqual(out[2].doppler_hz, 7.0)

    def test_gate_rejects_far_false_alarm(self):
        out = run(gapfill.DopplerGapFiller(gate_hz=4.0),
                  [([10.0], None), ([10.2], None), ([10.4, 60.0], [1.0, 5.0])])
        self.assertAlmostEqual(out[2].doppler_hz, 10.4)
        self.assertIn("gated", out[2].flags)
        self.assertIn("single", out[2].flags)
        # without the gate the paper's average is pulled toward the strong false alarm
        out = run(gapfill.DopplerGapFiller(gate_hz=4.0, use_gate=False),
                  [([10.0], None), ([10.2], None), ([10.4, 60.0], [1.0, 5.0])])
        self.assertGreater(out[2].doppler_hz, 30.0)

    def test_notch_miss_does_not_take_a_ghost(self):
        """The echo's Doppler goes -6 -> +3.6 Hz at 4 Hz/s through a 2 Hz notch (absent for
        1 s: |f| < 2 Hz is never detected) while an LTE ghost sits at -91 Hz (weaker, but
        alone while the echo is missing): the filler bridges the notch (|f| < 2 Hz there) and
        stays on the echo when it comes out; with the gate growing at 40 Hz/s it takes the
        ghost and every estimate after the notch is ~90 Hz off."""
        t = 0.05 * np.arange(48)
        truth = -6.0 + 4.0 * t
        seq = [([] if abs(f) < 2.0 else [f], None) if k < 8 or abs(f) < 2.0
               else ([f, -91.0], [1.0, 0.05]) for k, f in enumerate(truth)]
        for k, f in enumerate(truth):
            if abs(f) < 2.0:
                seq[k] = ([-91.0], [0.05])
        errs = {}
        for notch in (0.0, 2.0):
            out = run(gapfill.DopplerGapFiller(notch_hz=notch), seq)
            self.assertEqual(len(out), len(truth))
            errs[notch] = np.abs(np.array([h.doppler_hz for h in out]) - truth)
        inside = np.abs(truth) < 2.0
        self.assertLess(errs[2.0].max(), 1.0, errs[2.0])
        self.assertGreater(errs[0.0][~inside & (truth > 0)].max(), 50.0)

    def test_miss_from_the_notch_stays_in_it(self):
        """The echo slows into a 2 Hz notch (10 -> 2.5 Hz at -15 Hz/s) and stays there until
        the stream ends (a hover: the truth is |f| < 2 Hz, then 0): every hop bridged after it
        is within the notch and flagged 'notch'; on the last slope it would reach -10 Hz."""
        seq = [([10.0 - 0.75 * k], None) for k in range(11)] + [([], None)] * 30
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0), seq)
        self.assertEqual(len(out), 41)
        bridged = out[11:]
        self.assertTrue(all("extrapolated" in h.flags and "notch" in h.flags for h in bridged))
        self.assertLessEqual(max(abs(h.doppler_hz) for h in bridged), 2.0)
        far = run(gapfill.DopplerGapFiller(notch_hz=0.0), seq)[11:]
        self.assertLess(min(h.doppler_hz for h in far), -10.0)
        self.assertFalse(any("notch" in h.flags for h in far))

    def test_notch_gap_on_one_side_is_half_the_notch(self):
        """The echo slows from -6 Hz into a 2 Hz notch, decaying toward 0 Hz as a drone
        braking into a hover does (-6 exp(-t / 0.33 s): its rate falls with it), and comes
        out at -3 Hz on the same side (in between it was somewhere in (-2, 0) Hz, the notch
        hides where): the bridged hops are -1 Hz, the middle of that side, not the line
        between the edges (about -2.5 Hz)."""
        seq = [([-6.0 * np.exp(-0.15 * k)], None) for k in range(8)] + [([], None)] * 20 + \
            [([-3.0 - 0.5 * k], None) for k in range(4)]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), 32)
        gap = out[8:28]
        self.assertTrue(all("notch" in h.flags and "notch_crossing" not in h.flags for h in gap))
        for h in gap:
            self.assertIn("notch_one_sided", h.flags)
            self.assertAlmostEqual(h.doppler_hz, -1.0, places=9)

    def test_steady_entry_into_the_notch_may_cross_it(self):
        """flight-120s-00's rx1: the echo goes into a 2 Hz notch from above at a steady
        -16 Hz/s (a leg turning across the receiver's iso-Doppler line, not a braking drone),
        crosses 0 inside it, sits at -1.7 Hz for 4 s and comes back out above. In and out on
        the same side does not say which side it stayed on: the bridged hops are the notch's
        two-sided |f| < 2 Hz (flag notch without notch_one_sided) at its middle, 0 Hz, 1.7 Hz
        from the truth; the one-sided rule's +1 Hz was 2.7 Hz off for the whole stay, and the
        fusion's interval (0, 2) Hz pushed the track 10 m away."""
        t = 0.05 * np.arange(140)
        truth = np.where(t < 0.5, 10.0 - 16.0 * t, -1.7)
        truth = np.where(t >= 6.0, -1.7 + 16.0 * (t - 6.0), truth)
        out = through_notch(truth)
        stay = [h for h, f in zip(out, truth) if abs(f) < 2.0]
        self.assertGreater(len(stay), 100)
        for h in stay:
            self.assertIn("notch", h.flags)
            self.assertNotIn("notch_one_sided", h.flags)
            self.assertAlmostEqual(h.doppler_hz, 0.0, places=9)

    def test_short_stay_turned_on_its_side(self):
        """The echo comes down to a 2 Hz notch at a nearly steady -4 Hz/s and turns inside it
        at +1 Hz (a rounded turn: f = sqrt(1 + (4 (t - 2 s))^2) Hz; its curvature is 2 Hz/s^2
        at the edge, too little for the last second before it to show the turn), out again
        above after 0.87 s. At the rate it went in it could not have reached 0 and come back in
        that time (4 |f| / |f'| = 2.3 s): the bridged hops are one-sided, +1 Hz (the truth
        there is 1-2 Hz), not the two-sided |f| < 2 Hz."""
        t = 0.05 * np.arange(80)
        truth = np.sqrt(1.0 + (4.0 * (t - 2.0)) ** 2)
        out = through_notch(truth)
        stay = [h for h, f in zip(out, truth) if abs(f) < 2.0]
        self.assertGreater(len(stay), 10)
        for h in stay:
            self.assertIn("notch_one_sided", h.flags)
            self.assertAlmostEqual(h.doppler_hz, 1.0, places=9)

    def test_slowing_crossing_follows_its_bend(self):
        """The echo crosses a 2 Hz notch slowing down (f = 4 - 4 t + 0.6 t^2 Hz: -3.4 Hz/s
        going in at 0.54 s, -1.3 Hz/s coming out at 2.28 s; known-start-M1-10's two receivers
        cross so, both at once). Offline the crossing's bridged hops (flag notch_crossing)
        follow the cubic between the rates the echo went in and came out at (here the
        parabola itself): the truth to 0.05 Hz; the straight line between the edges is up to
        0.45 Hz off in the middle."""
        t = 0.05 * np.arange(60)
        truth = 4.0 - 4.0 * t + 0.6 * t * t
        out = through_notch(truth)
        gap = [(h, f) for h, f in zip(out, truth) if abs(f) < 2.0]
        self.assertGreater(len(gap), 30)
        self.assertTrue(all("notch_crossing" in h.flags for h, _ in gap))
        err = max(abs(h.doppler_hz - f) for h, f in gap)
        self.assertLess(err, 0.05, err)

    def test_s_shaped_crossing_follows_both_rates(self):
        """The echo crosses a 2 Hz notch fast, slow, fast (f = -2 (t - 2) - 0.5 (t - 2)^3 Hz:
        -3.1 Hz/s at both edges, -2 Hz/s at 0 Hz; 3rx-00's rx3 crosses so). Offline the
        crossing's misses wait for the rate the echo comes out at and follow the cubic between
        both rates: the truth to 0.05 Hz (each rate from a quadratic fit of a cubic); the
        straight line is 0.12 Hz off a quarter of the way across, and a parabola from the
        entry rate alone bends the other way (0.27 Hz off)."""
        t = 0.05 * np.arange(80)
        x = t - 2.0
        truth = -2.0 * x - 0.5 * x ** 3
        out = through_notch(truth)
        self.assertEqual([h.time_s for h in out], sorted(h.time_s for h in out))
        gap = [(h, f) for h, f in zip(out, truth) if abs(f) < 2.0]
        self.assertGreater(len(gap), 30)
        self.assertTrue(all("notch_crossing" in h.flags for h, _ in gap))
        err = max(abs(h.doppler_hz - f) for h, f in gap)
        self.assertLess(err, 0.08, err)
        for h, f in zip(out, truth):
            if abs(f) >= 2.0:
                self.assertAlmostEqual(h.doppler_hz, f, places=9)

    def test_weak_peak_at_the_notch_edge_is_not_the_echo(self):
        """The echo (|R| 1) slows from 6 Hz into a 2 Hz notch at -10 Hz/s and stays inside;
        during the stay a peak 20 dB weaker (|R| 0.1: canceller residue, a sidelobe) shows
        at -3.7 Hz, within the notch gate's reach, then the echo comes out at 2.5 Hz. The
        echo leaves the notch at about the power it went in with, so the weak peak is not
        it: the hops between are bridged inside the notch (|f| <= 2 Hz, flagged notch), and
        the weak peak is never taken (it would pull the Doppler to -3.7 Hz)."""
        seq = [([6.0 - 0.5 * k], [1.0]) for k in range(8)] + [([], None)] * 10 + \
            [([-3.7], [0.1])] + [([], None)] * 10 + [([2.5 + 0.5 * k], [1.0]) for k in range(4)]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), len(seq))
        stay = out[8:29]
        self.assertTrue(all("notch" in h.flags for h in stay), [h.flags for h in stay])
        self.assertLessEqual(max(abs(h.doppler_hz) for h in stay), 2.0)
        self.assertAlmostEqual(out[29].doppler_hz, 2.5, places=9)

    def test_echo_out_of_the_notch_replaces_a_ghost_start(self):
        """The echo is inside a 2 Hz notch (undetected) for the first 1.2 s while an LTE
        ghost line sits at a constant -165 Hz, 25 dB below the echo (|R| 0.056), in every
        hop: the filler can only start on the ghost. At 1.2 s the echo comes out of the notch
        at 2.1 Hz, rising at 5 Hz/s (|R| 1). It is 25 dB over every detection the track took
        and first seen at the notch edge, so it replaces the ghost within a few hops (flag
        reacquired) and every estimate from 1.5 s on is the echo's Doppler; followed by the
        gate alone the ghost would be kept and the estimates ~170 Hz off."""
        ghost = -165.0
        truth = [None] * 24 + [2.1 + 0.25 * k for k in range(56)]
        seq = [([ghost], [0.056]) if f is None else ([f, ghost], [1.0, 0.056]) for f in truth]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), len(seq))
        self.assertTrue(any("reacquired" in h.flags for h in out[24:30]))
        for h, f in zip(out[30:], truth[30:]):
            self.assertAlmostEqual(h.doppler_hz, f, places=6)

    def test_fast_crossing_followed_out_of_the_notch(self):
        """The echo crosses a 2 Hz notch at 80 Hz/s (a drone passing close to a receiver:
        shapes-03's figure-eight crosses at 70 Hz/s, above the filler's 40 Hz/s bound for a
        drone's acceleration; the bistatic geometry turns fast there): -3 Hz, a miss at
        +1 Hz, then 5, 9, 13 ... Hz, one detection per hop. Once a detection 5 Hz out of the
        notch moving away has been taken, the echo is out: every later detection is taken;
        held to the notch-edge gate it was bridged as inside the notch (2 Hz) while the echo
        ran to 60 Hz."""
        truth = [-23.0 + 4.0 * k for k in range(16)]
        out = through_notch(truth)
        self.assertIn("notch", out[6].flags)
        for h, f in zip(out[7:], truth[7:]):
            self.assertEqual(h.flags, ("single",))
            self.assertAlmostEqual(h.doppler_hz, f, places=9)

    def test_echo_turning_faster_than_the_gate_taken_back(self):
        """The echo sweeps at 120 Hz/s (6 Hz per hop: known-start-M1-09 passes a receiver so,
        -35 -> +59 Hz in 1.1 s), is missed for 10 hops (the CAF loses a sweeping echo), then
        slows to 20 Hz/s at 40 Hz. The forward gate, grown at 40 Hz/s from the last estimate
        (-26 Hz), reaches the echo only 6 hops later; those 6 hops hold the echo alone, 1 Hz
        apart at the same |R|: they are taken back from the first estimate the gate accepts
        (flag backward), and the misses are bridged from -26 to 40 Hz, the sweep's line
        (main: the 6 hops were interpolated up to 19 Hz below the echo)."""
        truth = [-50.0 + 6.0 * k if k <= 15 else 40.0 + (k - 15) for k in range(26)]
        seq = [([], None) if 5 <= k <= 14 else ([f], None) for k, f in enumerate(truth)]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), len(seq))
        for h, f in zip(out[15:21], truth[15:21]):
            self.assertIn("backward", h.flags)
            self.assertAlmostEqual(h.doppler_hz, f, places=9)
        for h, f in zip(out[5:15], truth[5:15]):
            self.assertAlmostEqual(h.doppler_hz, f, places=6)

    def test_weak_peak_in_the_gate_is_not_the_echo_beyond_it(self):
        """The sweep of test_echo_turning_faster_than_the_gate_taken_back, and in the 6 hops
        the forward gate misses, a peak 20 dB below the echo (|R| 0.1, a ghost or sidelobe)
        at -10 Hz, inside that gate: the hop's echo-power detection is beyond the gate, so
        the weak peak is not taken (3rx-03 rx2 at 15.05 s bridged toward one, 58 Hz off for
        1.4 s); the hops are the echo's, taken back at the gap's end."""
        truth = [-50.0 + 6.0 * k if k <= 15 else 40.0 + (k - 15) for k in range(26)]
        seq = [([], None) if 5 <= k <= 14 else
               ([f, -10.0], [1.0, 0.1]) if 15 <= k <= 20 else ([f], None)
               for k, f in enumerate(truth)]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), len(seq))
        for h, f in zip(out[5:], truth[5:]):
            self.assertAlmostEqual(h.doppler_hz, f, places=6)

    def test_reacquired_track_takes_its_lone_detections_back(self):
        """The filler starts on a line at -90 Hz (5 hops) that then vanishes; the echo is at
        10-12 Hz, alone in every hop, 100 Hz beyond a gate that grows at 40 Hz/s. After
        reacquire_hops (10) lone gated detections that agree the filler re-acquires; the 9
        hops before, which hold those very detections, are the new track's (flag backward),
        not the old line extrapolated (-90 Hz, 100 Hz off)."""
        seq = [([-90.0], None)] * 5 + [([10.0 + 0.1 * k], None) for k in range(20)]
        out = run(gapfill.DopplerGapFiller(notch_hz=2.0, latency_hops=None), seq)
        self.assertEqual(len(out), len(seq))
        self.assertIn("reacquired", out[14].flags)
        for k, h in enumerate(out[5:]):
            self.assertAlmostEqual(h.doppler_hz, 10.0 + 0.1 * k, places=9)
        self.assertTrue(all("backward" in h.flags for h in out[5:14]))

    def test_gate_rejects_a_ghost_jump(self):
        """A lone detection 90 Hz from the echo one hop (0.05 s) later is a jump of 1800 Hz/s,
        50 times what a drone's 3 m/s^2 gives at 1.85 GHz (2 a / lambda = 37 Hz/s): gated, the
        echo's line is bridged (interpolated) and kept."""
        seq = [([20.0 + 0.2 * k], None) for k in range(5)] + [([-70.8], None)] + \
            [([21.2 + 0.2 * k], None) for k in range(5)]
        out = run(gapfill.DopplerGapFiller(), seq)
        self.assertEqual(len(out), 11)
        self.assertIn("interpolated", out[5].flags)
        self.assertAlmostEqual(out[5].doppler_hz, 21.0, places=6)

    def test_reacquire_after_jump(self):
        seq = [([10.0], None)] * 3 + [([40.0], None)] * 12
        out = run(gapfill.DopplerGapFiller(gate_hz=4.0, max_rate_hz_per_s=10.0, reacquire_hops=10), seq)
        self.assertEqual(len(out), 15)
        self.assertAlmostEqual(out[-1].doppler_hz, 40.0)
        self.assertTrue(any("reacquired" in h.flags for h in out))

    def test_latency_bound_extrapolates(self):
        g = gapfill.DopplerGapFiller(latency_hops=2, gate_hz=10.0)
        out = []
        for k, f in enumerate([10.0, 11.0, 12.0]):
            out += g.push(det(0.05 * k, [f], k=k))
        n = len(out)
        for k in range(3, 6):         # three misses: the first exceeds the bound of 2
            out += g.push(det(0.05 * k, [], k=k))
        self.assertEqual(len(out), n + 1)
        self.assertIn("extrapolated", out[-1].flags)
        self.assertAlmostEqual(out[-1].doppler_hz, 13.0, places=6)

    def test_time_backwards_ignored_and_flagged(self):
        g = gapfill.DopplerGapFiller()
        out = g.push(det(1.0, [10.0]))
        self.assertEqual(g.push(det(0.5, [11.0])), [])
        self.assertEqual(g.push(det(1.0, [11.0])), [])
        out += g.push(det(1.05, [10.1]))
        self.assertEqual(g.num_backwards, 2)
        self.assertIn("after_time_backwards", out[-1].flags)
        self.assertTrue(all(np.isfinite(h.doppler_hz) for h in out))

    def test_nan_detections_dropped(self):
        out = run(gapfill.DopplerGapFiller(gate_hz=10.0),
                  [([10.0], None), ([np.nan], None), ([12.0], None)])
        self.assertAlmostEqual(out[1].doppler_hz, 11.0)

    def test_bad_parameters(self):
        for kw in ({"alpha": 1.5}, {"gate_hz": 0.0}, {"latency_hops": -1}, {"reacquire_hops": 0}):
            with self.assertRaises(ValueError):
                gapfill.DopplerGapFiller(**kw)

    def test_recovers_noisy_doppler_baseline_fails(self):
        """Noise 0.2 Hz, 5% false alarms, 5% misses on the U-shape: the gap-filled
        Doppler stays within 1 Hz of the truth at >= 99% of hops; the baseline
        (highest peak) is more than 5 Hz off at >= 2% of hops."""
        rec = preset_receivers(8, axes_deg=(0.0, 10.0))
        traj = preset_trajectory("u-shape")
        dets = synthesize_detections(rec, traj, doppler_sigma_hz=0.2, p_false=0.05,
                                             p_miss=0.05, aoa_sigma_deg=1.5, seed=4)
        links = make_links(rec)
        for l in links:
            mine = [d for d in dets if d.receiver == l.name]
            out = gapfill.fill_all(mine)
            t = np.array([h.time_s for h in out])
            truth = geometry.bistatic_doppler_hz(traj.position(t), traj.velocity(t),
                                                         l.tx, l.doppler_rx, l.wavelength)
            err = np.abs(np.array([h.doppler_hz for h in out]) - truth)
            base = np.array([d.baseline_doppler_hz for d in mine if d.valid])
            berr = np.abs(base - truth[:len(base)])
            self.assertGreaterEqual(np.mean(err < 1.0), 0.99, l.name)
            self.assertGreaterEqual(np.mean(berr > 5.0), 0.02, l.name)

    def test_block_through_message_ports(self):
        tb = gr.top_block()
        blk = gapfill.doppler_gapfill("rx1", gate_hz=10.0)
        dbg = blocks.message_debug()
        tb.msg_connect((blk, "doppler"), (dbg, "store"))
        tb.start()
        port = pmt.intern("detections")
        blk._post(port, detection.to_pmt(det(0.0, [10.0])))
        blk._post(port, detection.to_pmt(det(0.05, [], k=1)))
        blk._post(port, detection.to_pmt(det(0.07, [5.0], rx="other")))
        blk._post(port, detection.to_pmt(det(0.10, [12.0], k=2)))
        deadline = time.time() + 5
        while dbg.num_messages() < 3 and time.time() < deadline:
            time.sleep(0.01)
        tb.stop()
        tb.wait()
        self.assertEqual(dbg.num_messages(), 3)
        hops = [gapfill.hop_from_pmt(dbg.get_message(i)) for i in range(3)]
        np.testing.assert_allclose([h.doppler_hz for h in hops], [10, 11, 12])
        self.assertIn("interpolated", hops[1].flags)
        self.assertEqual(blk.num_ignored, 1)


if __name__ == "__main__":
    gr_unittest.run(qa_gapfill)
