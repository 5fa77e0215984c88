#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Doppler Kalman smoothing: noise reduction with known answers, fixed lag, the block."""

import time

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest

from gnuradio.bistatic.tracking import doppler_kalman, gapfill

from gnuradio.bistatic import geometry
from gnuradio.bistatic.qa_fixtures import preset_receivers, preset_trajectory, synthesize_detections
from gnuradio.bistatic.tracking.links import make_links
from gnuradio.bistatic.tracking.records import Hop


def truth_and_filled(seed, sigma=0.2):
    rec = preset_receivers(8, axes_deg=(0.0, 10.0))
    traj = preset_trajectory("triangle")
    dets = synthesize_detections(rec, traj, doppler_sigma_hz=sigma, p_false=0.05,
                                         p_miss=0.05, aoa_sigma_deg=1.5, seed=seed)
    l = make_links(rec)[0]
    out = gapfill.fill_all([d for d in dets if d.receiver == l.name])
    t = np.array([h.time_s for h in out])
    truth = geometry.bistatic_doppler_hz(traj.position(t), traj.velocity(t),
                                                 l.tx, l.doppler_rx, l.wavelength)
    return t, out, truth


class qa_doppler_kalman(gr_unittest.TestCase):

    def test_linear_doppler_noise_reduced(self):
        rng = np.random.default_rng(1)
        t = np.arange(400) * 0.05
        truth = 20.0 - 3.0 * t
        f = truth + 0.5 * rng.normal(size=len(t))
        fs, rate = doppler_kalman.smooth(t, f, sigma_hz=0.5)
        rms_raw = np.sqrt(np.mean((f - truth) ** 2))
        rms = np.sqrt(np.mean((fs - truth)[20:-20] ** 2))
        self.assertLess(rms, 0.5 * rms_raw)
        self.assertAlmostEqual(np.median(rate), -3.0, delta=0.3)
        ff, _ = doppler_kalman.smooth(t, f, sigma_hz=0.5, rts=False)
        self.assertLess(np.sqrt(np.mean((ff - truth)[40:] ** 2)), rms_raw)

    def test_noise_free_smoothing_is_unbiased_on_a_line(self):
        t = np.arange(100) * 0.05
        fs, _ = doppler_kalman.smooth(t, 5.0 + 2.0 * t)
        np.testing.assert_allclose(fs, 5.0 + 2.0 * t, atol=5e-3)  # prior on the rate: tiny start bias

    def test_gapfilled_then_smoothed_within_tolerance(self):
        """Stated tolerance (docs/tracking.md): after gap-filling and RTS smoothing
        of 0.2 Hz noise with 5% false alarms and misses on the triangle: RMS error
        < 0.17 Hz, 99% of hops within 0.7 Hz, all within 1.5 Hz (the worst is the
        sharp corner, 3 m radius at 4.5 m/s); RMS below the gap-filled one's."""
        t, out, truth = truth_and_filled(seed=2)
        f = np.array([h.doppler_hz for h in out])
        fs, _ = doppler_kalman.smooth(t, f, [h.flags for h in out])
        rms_f = np.sqrt(np.mean((f - truth) ** 2))
        rms_s = np.sqrt(np.mean((fs - truth) ** 2))
        self.assertLess(rms_s, 0.17)
        self.assertLess(rms_s, 0.8 * rms_f)
        self.assertLess(np.percentile(np.abs(fs - truth), 99), 0.7)
        self.assertLess(np.max(np.abs(fs - truth)), 1.5)

    def test_fixed_lag_delay_and_flush(self):
        t, out, truth = truth_and_filled(seed=3)
        sm = doppler_kalman.DopplerSmoother(lag_hops=10)
        res = []
        for k, h in enumerate(out[:50]):
            r = sm.push(h)
            res += r
            self.assertEqual(len(res), max(0, k + 1 - 10))
        res += sm.flush()
        self.assertEqual(len(res), 50)
        self.assertEqual([h.time_s for h in res], [h.time_s for h in out[:50]])
        err = np.abs(np.array([h.doppler_hz for h in res]) - truth[:50])
        self.assertLess(np.sqrt(np.mean(err[5:] ** 2)), 0.25)

    def test_bad_parameters(self):
        with self.assertRaises(ValueError):
            doppler_kalman.DopplerKalman(sigma_hz=0.0)
        with self.assertRaises(ValueError):
            doppler_kalman.DopplerKalman(accel_sigma_hz_per_s2=float("nan"))
        with self.assertRaises(ValueError):
            doppler_kalman.DopplerSmoother(lag_hops=-1)

    def test_block_through_message_ports(self):
        tb = gr.top_block()
        blk = doppler_kalman.doppler_smoother(sigma_hz=0.5, lag_hops=0)
        dbg = blocks.message_debug()
        tb.msg_connect((blk, "doppler"), (dbg, "store"))
        tb.start()
        for k in range(20):
            h = Hop("rx1", 0.05 * k, k, 10.0 + k, ("single",), 1, None, 1.0)
            blk._post(pmt.intern("doppler"), gapfill.hop_to_pmt(h))
        deadline = time.time() + 60  # a loaded CI machine: wait for the messages, not a fixed time
        while dbg.num_messages() < 20 and time.time() < deadline:
            time.sleep(0.01)
        tb.stop()
        tb.wait()
        self.assertEqual(dbg.num_messages(), 20)
        last = gapfill.hop_from_pmt(dbg.get_message(19))
        self.assertIn("smoothed", last.flags)
        self.assertAlmostEqual(last.doppler_hz, 29.0, delta=0.3)


if __name__ == "__main__":
    gr_unittest.run(qa_doppler_kalman)
