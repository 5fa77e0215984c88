#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""LTE-like downlink generator and the real-capture loader: known answers."""

import os
import warnings

import numpy as np
from scipy import signal
from gnuradio import gr_unittest

from gnuradio.bistatic import lte, lte_capture
from gnuradio.bistatic.testing import main, needs_shared_data, shared_data_dir

DATA = shared_data_dir()
STRONG = os.path.join(DATA, "f1860_s1.92_g0_1s_strong.bin")
WEAK = os.path.join(DATA, "f1860_s1.92_g0_1s.bin")


def pss_template(gen):
    """The PSS symbol of gen's cell at gen's output rate."""
    w = lte.pss_waveform(gen.cell_id % 3, gen.fft_size)
    if gen._resampler is None:
        return w
    rs = lte.FftResampler(gen.lte_rate_hz, gen.sample_rate_hz, gen.occupied_hz)
    pad = np.zeros(rs.latency_in() + 4 * gen.fft_size, np.complex64)
    y = rs.process(np.concatenate([w, pad]))
    return y[: int(len(w) * gen.sample_rate_hz / gen.lte_rate_hz)]


class qa_lte(gr_unittest.TestCase):

    def test_pss_every_5ms(self):
        for fs in (2.5e6, 1.92e6):
            g = lte.LteDownlink(fs, cell_id=142, seed=4)
            x = g.generate(int(0.04 * fs))
            t = pss_template(g)
            c = np.abs(signal.correlate(x, t, mode="valid"))
            peaks, _ = signal.find_peaks(c, height=0.5 * c.max(), distance=int(0.001 * fs))
            d = np.diff(peaks)
            self.assertGreaterEqual(len(peaks), 7, fs)
            self.assertTrue(np.all(np.abs(d - 0.005 * fs) <= 1), (fs, d))
            # the PSS stands far above the rest of the correlation
            self.assertGreater(c[peaks].min() / np.median(c), 8)

    def test_spectrum_in_slice(self):
        g = lte.LteDownlink(2.5e6, seed=2)
        x = g.generate(500000)
        f, p = signal.welch(x, fs=2.5e6, nperseg=2048, return_onesided=False)
        inside = np.abs(f) <= g.occupied_hz / 2
        outside = np.abs(f) > g.occupied_hz / 2 + 60e3
        self.assertLess(10 * np.log10(p[outside].sum() / p[inside].sum()), -30)
        self.assertLessEqual(g.occupied_hz, 2.5e6 * 0.9 + 15e3)
        # load varies: the per-subframe power is not constant
        sub = np.mean(np.abs(x[: 2500 * 100].reshape(100, 2500)) ** 2, axis=1)
        self.assertGreater(sub.std() / sub.mean(), 0.1)

    def test_power_normalized(self):
        for fs in (2.5e6, 1.92e6):
            x = lte.LteDownlink(fs, seed=3).generate(int(fs))
            self.assertAlmostEqual(np.mean(np.abs(x) ** 2), 1.0, delta=0.1)

    def test_chunked_equals_one_shot(self):
        a = lte.LteDownlink(2.5e6, seed=9).generate(300001)
        g = lte.LteDownlink(2.5e6, seed=9)
        parts = [g.generate(n) for n in (1, 999, 12345, 65536, 100000)]
        parts.append(g.generate(300001 - sum(len(p) for p in parts)))
        np.testing.assert_array_equal(a, np.concatenate(parts))

    def test_bad_parameters(self):
        with self.assertRaises(ValueError):
            lte.LteDownlink(-1.0)
        with self.assertRaises(ValueError):
            lte.LteDownlink(2.5e6, cell_id=600)
        with self.assertRaises(ValueError):
            lte.LteDownlink(0.5e6)

    @needs_shared_data(STRONG, WEAK)
    def test_capture_header_and_cfo(self):
        hdr = lte_capture.read_header(STRONG)
        self.assertEqual(hdr["center_hz"], 1.86e9)
        self.assertEqual(hdr["sample_rate_hz"], 1.92e6)
        hdr, iq = lte_capture.read_capture(STRONG)
        self.assertEqual(len(iq), 1920000)
        self.assertLess(np.max(np.abs(iq.real)), 1.0)
        f = lte_capture.estimate_cfo_hz(iq, hdr["sample_rate_hz"])
        self.assertAlmostEqual(f, -41.8e3, delta=300)
        # the weaker capture: same dongle, a noisier estimate
        hdr, iq = lte_capture.read_capture(WEAK)
        self.assertAlmostEqual(lte_capture.estimate_cfo_hz(iq, hdr["sample_rate_hz"]), -42.5e3,
                               delta=3e3)

    def test_cfo_known_answer(self):
        # a synthetic downlink shifted by a known offset
        g = lte.LteDownlink(1.92e6, cell_id=7, seed=1)
        x = g.generate(192000)
        x = x * np.exp(2j * np.pi * -23456.0 * np.arange(len(x)) / 1.92e6)
        self.assertAlmostEqual(lte_capture.estimate_cfo_hz(x, 1.92e6), -23456.0, delta=20)

    @needs_shared_data(STRONG)
    def test_capture_illuminator(self):
        ci = lte_capture.CaptureIlluminator(STRONG, 2.5e6, cfo_hz=-41.8e3)
        self.assertEqual(ci.sample_rate_hz, 2.5e6)
        x = ci.generate(int(2.5 * 2.5e6))  # longer than the capture: loops
        self.assertAlmostEqual(np.mean(np.abs(x) ** 2), 1.0, delta=0.05)
        L = ci.loop_samples
        np.testing.assert_array_equal(x[:1000], x[L:L + 1000])
        with self.assertRaises(lte_capture.CaptureError) as cm:
            lte_capture.read_capture("/nonexistent/x.bin")
        self.assertIn("/nonexistent/x.bin", str(cm.exception))


if __name__ == "__main__":
    main()
