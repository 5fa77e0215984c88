#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""AoA: estimates from simulated ULA snapshots, triangulation with exact angles."""

import math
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

    def test_triangulation_rows(self):
        """Rows with a missing bearing use the others; a row with one bearing, two 1 deg
        apart or a point behind a receiver does not cross."""
        rxs = np.array([[0.0, 0.0], [40.0, 0.0], [10.0, -5.0]])
        p = np.array([20.0, 27.0])
        b = np.array([np.degrees(np.arctan2(p[1] - r[1], p[0] - r[0])) for r in rxs])
        nan = float("nan")
        rows = np.array([b, [b[0], nan, b[2]], [nan, b[1], nan], [90.0, 91.0, nan],
                         [-45.0, 45.0, nan]])
        q, ok = aoa.triangulate_rows(rxs, rows)
        self.assertEqual(ok.tolist(), [True, True, False, False, False])
        np.testing.assert_allclose(q[:2], [p, p], atol=1e-9)
        self.assertTrue(np.all(np.isnan(q[2:])))

    def test_bearing_is_the_direction_from_the_array_centre(self):
        """A 4-element half-wavelength array at (0, 0) and one at (40, 0), axes 10 and 170
        deg, a target 30-60 m in front: each element's snapshot from its own exact path
        length |p - e_m| (a spherical wavefront, no plane-wave model; e_m = element 0 + m d
        along the axis). The estimator's angle is the direction from the array centre
        (within 0.01 deg), not from element 0 (0.1-0.25 deg off at these ranges), and the
        bearings triangulated as rays from the links' aoa_rx land within 1 cm of the target
        (as rays from element 0: 5-20 cm off)."""
        from gnuradio.bistatic.tracking.links import make_links
        from gnuradio.bistatic.tracking.start import triangulate_sides
        d = LAM / 2
        rec = [dict(name=f"rx{k + 1}", position_m=pos, illuminator_m=[pos[0], -200.0],
                    carrier_hz=1.85e9, num_elements=4,
                    array=dict(spacing_m=d, axis_deg=axis))
               for k, (pos, axis) in enumerate((([0.0, 0.0], 10.0), ([40.0, 0.0], 170.0)))]
        links = make_links(rec)
        far_from_element0 = []
        for p in ([20.0, 30.0], [5.0, 45.0], [32.0, 60.0]):
            p = np.array(p)
            th = []
            for l in links:
                u = geometry.direction(l.axis_deg)
                e = l.rx + np.outer(np.arange(4) * d, u)
                x = np.exp(-2j * np.pi * np.linalg.norm(p - e, axis=1) / LAM)
                got = l.estimator.estimate(x)
                centre = float(aoa.true_angle_from_axis_deg(p, l.aoa_rx, l.axis_deg))
                self.assertLess(abs(got - centre), 0.01, (p, l.name, got, centre))
                far_from_element0.append(
                    abs(got - float(aoa.true_angle_from_axis_deg(p, l.rx, l.axis_deg))))
                th.append(got)
            sides = [geometry.side_of_axis(math.atan2(*(p - l.aoa_rx)[::-1]), l.axis_deg)
                     for l in links]
            q = triangulate_sides(links, th, sides)
            self.assertLess(np.linalg.norm(q - p), 0.01, (p, q))
        self.assertGreater(min(far_from_element0), 0.05, far_from_element0)

    def test_bearing_noise_measured_on_the_snapshot(self):
        """4- and 8-element arrays with element gain and phase errors (+-1 dB, 15 deg rms:
        a fixed pattern, not noise) and complex noise independent per element at 20-35 dB
        per element, the echo over 40-140 deg: the monitor's per-hop sigma (at broadside,
        grown as 1/sin(theta) here) matches the scatter of the beamscan bearings about
        their mean (the pattern's bias removed) within 20 %, however large the pattern's
        residual; sigma follows the snapshot's power (a hop 6 dB weaker: twice the sigma)."""
        rng = np.random.default_rng(4)
        d = LAM / 2
        for M in (4, 8):
            for snr_db in (20.0, 35.0):
                g = 10 ** (rng.uniform(-1, 1, M) / 20) * np.exp(1j * rng.normal(0, 0.26, M))
                est = aoa.AoaEstimator(M, d, 0.0, 1.85e9)
                mon = aoa.BearingNoiseMonitor(est)
                ratios = []
                for th in (40.0, 65.0, 90.0, 115.0, 140.0):
                    a = g * geometry.steering_vector(th, M, d, LAM)
                    got, pred = [], []
                    for _ in range(200):
                        n = (rng.normal(size=M) + 1j * rng.normal(size=M)) / np.sqrt(2)
                        x = a * np.exp(1j * rng.uniform(0, 6.28)) + n * 10 ** (-snr_db / 20)
                        t_hat = est.estimate(x)
                        mon.push(x, t_hat)
                        s = mon.sigma_deg(x, t_hat)
                        if np.isfinite(s):
                            got.append(t_hat)
                            pred.append(s / math.sin(math.radians(th)))
                    ratios.append(np.sqrt(np.mean(np.square(pred))) / np.std(got))
                self.assertLess(np.max(np.abs(np.array(ratios) - 1.0)), 0.2, (M, snr_db, ratios))
                x = g * geometry.steering_vector(90.0, M, d, LAM)
                t_hat = est.estimate(x)
                self.assertAlmostEqual(mon.sigma_deg(0.5 * x, t_hat) / mon.sigma_deg(x, t_hat),
                                       2.0, places=3)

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
