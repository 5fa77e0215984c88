#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""AoA: estimates from simulated ULA snapshots, triangulation with exact angles."""

import time

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest

from gnuradio.bistatic import geometry
from gnuradio.bistatic.tracking import aoa, gapfill
from gnuradio.bistatic.tracking.records import Hop

LAM = geometry.wavelength_m(1.85e9)


def snapshot(theta, m=8, spacing=0.081, snr_db=40.0, rng=None):
    rng = rng or np.random.default_rng(0)
    a = geometry.steering_vector(theta, m, spacing, LAM) * np.exp(1j * rng.uniform(0, 6.28))
    n = (rng.normal(size=m) + 1j * rng.normal(size=m)) * 10 ** (-snr_db / 20) / np.sqrt(2)
    return (a + n).astype(np.complex64)


class qa_aoa(gr_unittest.TestCase):

    def test_high_snr_within_half_degree(self):
        rng = np.random.default_rng(5)
        for method in ("beamscan", "music"):
            est = aoa.AoaEstimator(8, 0.081, 0.0, 1.85e9, method)
            for theta in (15.0, 37.3, 60.0, 90.0, 118.8, 150.0, 165.0):
                got = est.estimate(snapshot(theta, rng=rng))
                self.assertLess(abs(got - theta), 0.5, (method, theta, got))

    def test_phase_errors_measured_on_the_echo(self):
        """Random element phases (rms 10 deg) and gains (+-1 dB) on 4-element half-wavelength
        arrays, the echo from angles spread over 60-120 deg: the monitor's phase rms is that
        of the drawn phases' part no plane wave fits (their least-squares line across the
        elements removed by np.polyfit), within 0.5 deg; over 300 arrays the bias sigma it
        predicts at broadside matches the spread of the beamscan bearing errors there, within
        20 % (the errors: estimate minus the true angle). Aligned arrays: under 0.1 deg."""
        rng = np.random.default_rng(11)
        d = LAM / 2
        m = np.arange(4)
        predicted, errors = [], []
        for _ in range(300):
            phi = rng.normal(0.0, np.radians(10.0), 4)
            g = 10 ** (rng.uniform(-1, 1, 4) / 20) * np.exp(1j * phi)
            est = aoa.AoaEstimator(4, d, 0.0, 1.85e9)
            mon = aoa.PhaseErrorMonitor(est)
            for th in rng.uniform(60.0, 120.0, 30):
                x = g * geometry.steering_vector(th, 4, d, LAM) * np.exp(1j * rng.uniform(0, 6.28))
                x += (rng.normal(size=4) + 1j * rng.normal(size=4)) * 1e-3
                mon.push(x, est.estimate(x))
            rest = phi - np.polyval(np.polyfit(m, phi, 1), m)
            expected = np.degrees(np.sqrt(np.sum(rest ** 2) / 2))
            self.assertLess(abs(mon.phase_sigma_deg() - expected), 0.5)
            predicted.append(mon.bias_sigma_deg(90.0))
            x = g * geometry.steering_vector(90.0, 4, d, LAM)
            errors.append(est.estimate(x) - 90.0)
        ratio = np.sqrt(np.mean(np.square(predicted))) / np.std(errors)
        self.assertLess(abs(ratio - 1.0), 0.2, ratio)
        est = aoa.AoaEstimator(4, d, 0.0, 1.85e9)
        mon = aoa.PhaseErrorMonitor(est)
        for th in rng.uniform(60.0, 120.0, 30):
            x = snapshot(th, m=4, spacing=d, rng=rng)
            mon.push(x, est.estimate(x))
        self.assertLess(mon.bias_sigma_deg(), 0.1)

    def test_music_several_snapshots(self):
        rng = np.random.default_rng(6)
        est = aoa.AoaEstimator(8, 0.081, 0.0, 1.85e9, "music")
        x = np.array([snapshot(72.0, snr_db=15.0, rng=rng) for _ in range(10)])
        self.assertLess(abs(est.estimate(x) - 72.0), 1.0)

    def test_useless_snapshot_is_nan(self):
        est = aoa.AoaEstimator(4, 0.081, 0.0, 1.85e9)
        self.assertTrue(np.isnan(est.estimate(np.zeros(4))))
        self.assertTrue(np.isnan(est.estimate(np.full(4, np.nan))))
        self.assertTrue(np.isnan(est.estimate(np.ones(3))))

    def test_true_angle_and_mirror_candidates(self):
        rx = np.array([1.0, 2.0])
        p = rx + 10 * np.array([np.cos(np.radians(70)), np.sin(np.radians(70))])
        theta = float(aoa.true_angle_from_axis_deg(p, rx, 20.0))
        self.assertAlmostEqual(theta, 50.0)
        b = aoa.candidate_bearings_deg(theta, 20.0)
        self.assertAlmostEqual(b[0], 70.0)
        self.assertAlmostEqual(b[1], -30.0)
        # below the axis: the same |angle|
        q = rx + 10 * np.array([np.cos(np.radians(-30)), np.sin(np.radians(-30))])
        self.assertAlmostEqual(float(aoa.true_angle_from_axis_deg(q, rx, 20.0)), 50.0)

    def test_triangulation_exact(self):
        rxs = np.array([[0.0, 0.0], [40.0, 0.0], [10.0, -5.0]])
        for p in ([20.0, 27.0], [8.0, 34.0], [-5.0, 12.0]):
            b = [np.degrees(np.arctan2(p[1] - r[1], p[0] - r[0])) for r in rxs]
            np.testing.assert_allclose(aoa.triangulate(rxs[:2], b[:2]), p, atol=1e-9)
            np.testing.assert_allclose(aoa.triangulate(rxs, b), p, atol=1e-9)

    def test_triangulation_degenerate(self):
        self.assertIsNone(aoa.triangulate([[0, 0], [40, 0]], [90.0, 90.0]))      # parallel
        self.assertIsNone(aoa.triangulate([[0, 0], [40, 0]], [-45.0, 45.0]))     # behind both
        self.assertIsNone(aoa.triangulate([[0, 0], [40, 0]], [45.0, float("nan")]))

    def test_bad_parameters(self):
        for args in ((1, 0.081, 0.0, 1.85e9), (8, 0.0, 0.0, 1.85e9), (8, 0.081, float("nan"), 1.85e9),
                     (8, 0.081, 0.0, -1.0)):
            with self.assertRaises(ValueError):
                aoa.AoaEstimator(*args)
        with self.assertRaises(ValueError):
            aoa.AoaEstimator(8, 0.081, 0.0, 1.85e9, "esprit")

    def test_block_through_message_ports(self):
        tb = gr.top_block()
        blk = aoa.aoa_estimator(8, 0.081, 0.0, 1.85e9)
        dbg = blocks.message_debug()
        tb.msg_connect((blk, "aoa"), (dbg, "store"))
        tb.start()
        for k, th in enumerate((40.0, 100.0)):
            h = Hop("rx1", 0.05 * k, k, 3.0, ("single",), 1, snapshot(th), 1.0)
            blk._post(pmt.intern("doppler"), gapfill.hop_to_pmt(h))
        h.snapshot = None
        blk._post(pmt.intern("doppler"), gapfill.hop_to_pmt(h))
        deadline = time.time() + 5
        while dbg.num_messages() < 3 and time.time() < deadline:
            time.sleep(0.01)
        tb.stop()
        tb.wait()
        self.assertEqual(dbg.num_messages(), 3)
        got = [pmt.to_double(pmt.dict_ref(dbg.get_message(i), pmt.intern("aoa_deg"), pmt.PMT_NIL))
               for i in range(3)]
        self.assertLess(abs(got[0] - 40.0), 0.5)
        self.assertLess(abs(got[1] - 100.0), 0.5)
        self.assertTrue(np.isnan(got[2]))


if __name__ == "__main__":
    gr_unittest.run(qa_aoa)
