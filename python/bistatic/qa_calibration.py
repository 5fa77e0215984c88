#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Array calibration from the direct path: the real canceller block in a flowgraph.

Signals are built here with numpy: a ULA with random element phases (up to 180 deg)
and gains (0-2 dB) sees the direct path from a known angle (fractional delay), a
static clutter path and a moving echo from other angles. The truth is the gains the
test drew and the echo's angle; the echo's snapshot is its CAF cell computed here on
the canceller's cleaned output, and its angle comes from aoa.AoaEstimator (beamscan).
"""

import glob
import math
import os
import sys
import unittest

import numpy as np
from gnuradio import blocks, gr

from gnuradio.bistatic import calibration, lte, lte_capture, multicit_canceller
from gnuradio.bistatic.tracking import aoa

FS = 1.92e6
CARRIER_HZ = 1.86e9
LAMBDA = 299792458.0 / CARRIER_HZ
SPACING = LAMBDA / 2
CIT_S = 0.05
ECHO_DELAY, ECHO_DOPPLER_HZ = 30, 40.0
SKIP_RETURN_CODE = 77  # ctest's SKIP_RETURN_CODE for this test (python/bistatic/CMakeLists.txt)


def steer(theta_deg, m):
    """Plane wave from theta (deg from the axis) on a half-wavelength ULA: exp(j pi m cos)."""
    return np.exp(1j * np.pi * np.arange(m) * math.cos(math.radians(theta_deg)))


def delayed(x, d):
    """x delayed by d samples (fractional; circular, band-limited by the FFT grid)."""
    f = np.fft.fftfreq(len(x))
    return np.fft.ifft(np.fft.fft(x) * np.exp(-2j * np.pi * f * d)).astype(np.complex64)


def random_gains(rng, m, phase_sigma_deg=None):
    """Gains 0-2 dB; phases uniform over +-180 deg, or normal with phase_sigma_deg."""
    phase = (rng.uniform(-np.pi, np.pi, m) if phase_sigma_deg is None
             else np.radians(phase_sigma_deg) * rng.standard_normal(m))
    gain_db = rng.uniform(0.0, 2.0, m)
    return 10 ** (gain_db / 20) * np.exp(1j * phase)


def scene(x, m, gains, enb_deg, echo_deg, rng, signal_amp=1.0, noise_power=1e-4,
          step_at=None, gains_after=None):
    """Surveillance channels: element gain times (direct path at 1.3 samples + clutter
    at 9 samples from 150 deg + echo at 30 samples / 40 Hz), all scaled by signal_amp,
    plus element noise."""
    n = len(x)
    direct = delayed(x, 1.3) * signal_amp
    clutter = 0.1 * signal_amp * np.roll(x, 9)
    echo = 0.01 * signal_amp * np.roll(x, ECHO_DELAY) * np.exp(2j * np.pi * ECHO_DOPPLER_HZ * np.arange(n) / FS)
    a_d, a_c, a_e = steer(enb_deg, m), steer(150.0, m), steer(echo_deg, m)
    g = np.tile(gains, (n, 1))
    if step_at is not None:
        g[step_at:] = gains_after
    surv = []
    for k in range(m):
        s = g[:, k] * (a_d[k] * direct + a_c[k] * clutter + a_e[k] * echo)
        s += math.sqrt(noise_power / 2) * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
        surv.append(s.astype(np.complex64))
    return surv


def run_canceller(x, surv):
    """The block in a flowgraph: (cleaned channels, direct_path messages)."""
    m = len(surv)
    tb = gr.top_block()
    canc = multicit_canceller(FS, m, 16, CIT_S, 0, 1e-6, 8, 4, "fc32")
    tb.connect(blocks.vector_source_c(x.astype(np.complex64).tolist()), (canc, 0))
    sinks = []
    for k in range(m):
        tb.connect(blocks.vector_source_c(surv[k].tolist()), (canc, k + 1))
        sinks.append(blocks.vector_sink_c())
        tb.connect((canc, k + 1), sinks[-1])
    tb.connect((canc, 0), blocks.null_sink(gr.sizeof_gr_complex))
    dbg = blocks.message_debug()
    tb.msg_connect(canc, "direct_path", dbg, "store")
    tb.run()
    clean = [np.asarray(s.data(), complex) for s in sinks]
    return clean, [dbg.get_message(i) for i in range(dbg.num_messages())]


def echo_snapshot(clean, x, a, b):
    """The echo's CAF cell on every cleaned element over samples [a, b)."""
    n = np.arange(a, b)
    ref = np.conj(np.roll(x, ECHO_DELAY)[a:b]) * np.exp(-2j * np.pi * ECHO_DOPPLER_HZ * n / FS)
    return np.array([np.sum(c[a:b] * ref) for c in clean])


def lte_reference(n, seed):
    return lte.LteDownlink(sample_rate_hz=FS, bandwidth_hz=FS, seed=seed).generate(n)


def capture_reference(n):
    data = os.path.join(os.environ.get("BISTATIC_SHARED_DIR", "/work/shared"), "data")
    files = sorted(glob.glob(os.path.join(data, "f1860_s1.92_g0_1s_strong.bin")))
    if not files:
        return None
    _, iq = lte_capture.read_capture(files[0])
    x = iq[:n].astype(complex)
    x -= x.mean()
    return (x / math.sqrt(np.mean(np.abs(x) ** 2))).astype(np.complex64)


class qa_calibration(unittest.TestCase):
    skipped_data = False

    def calibrate(self, m, x, seed, enb_deg=62.0, echo_deg=108.0, phase_sigma_deg=None, **kw):
        rng = np.random.default_rng(seed)
        gains = random_gains(rng, m, phase_sigma_deg)
        surv = scene(x, m, gains, enb_deg, echo_deg, rng, **kw)
        clean, msgs = run_canceller(x, surv)
        cal = calibration.DirectPathCalibrator(m, SPACING, CARRIER_HZ, enb_deg)
        for msg in msgs:
            c = cal.update(msg)
        return gains, clean, msgs, cal, c

    def check_array(self, m, x, seed, label, phase_sigma_deg=None, min_bias_deg=1.0):
        gains, clean, msgs, cal, c = self.calibrate(m, x, seed, phase_sigma_deg=phase_sigma_deg)
        self.assertGreaterEqual(len(msgs), int(len(x) / FS / CIT_S) - 2)
        self.assertTrue(c.valid, c.reason)
        self.assertEqual(c.restarts, 0)
        truth = gains / gains[0]
        err = np.abs(c.gains - truth) / np.abs(truth)
        phase_err = np.degrees(np.abs(np.angle(c.gains / truth)))
        # clutter 20 dB below the direct path, 7.7 samples away, leaks ~0.5 % (Boost t11)
        self.assertLess(err.max(), 0.01, (label, err))
        self.assertLess(phase_err.max(), 0.5)
        # the scatter of the sub-CIT estimates is small and reported per element
        self.assertEqual(c.residual.shape, (m,))
        self.assertLess(np.nanmax(c.residual), 0.01)
        self.assertTrue(np.all(c.phase_std_deg[1:] < 0.1))
        # the echo's bearing from its CAF snapshot over the last 0.3 s
        snap = echo_snapshot(clean, x, len(x) - int(0.3 * FS), len(x))
        est = aoa.AoaEstimator(m, SPACING, 0.0, CARRIER_HZ)
        raw = est.estimate(snap)
        fixed = est.estimate(cal.apply(snap))
        # the element gains times the steering: the snapshot the test built, exactly
        ideal = est.estimate(steer(108.0, m))
        print(f"{label}: M={m} max |g err| {err.max():.2e} (phase {phase_err.max():.3f} deg), "
              f"echo 108 deg: uncalibrated {raw:.2f}, calibrated {fixed:.3f} "
              f"(ideal steering {ideal:.3f}), residual {np.nanmax(c.residual):.2e}")
        self.assertLess(abs(fixed - 108.0), 0.3)
        self.assertGreater(abs(raw - 108.0), min_bias_deg)
        return c

    def test_001_four_and_eight_elements_lte_like(self):
        x = lte_reference(int(0.6 * FS), 3)
        for m, seed in ((4, 11), (8, 12)):
            self.check_array(m, x, seed, "LTE-like")
        # the class: phase errors of 15 deg rms (measured bias 0.31 deg uncalibrated)
        self.check_array(4, x, 13, "LTE-like, phase sigma 15 deg", phase_sigma_deg=15.0,
                         min_bias_deg=0.2)

    def test_002_real_capture(self):
        x = capture_reference(int(0.6 * FS))
        if x is None:
            type(self).skipped_data = True
            self.skipTest("no /work/shared/data/f1860_s1.92_g0_1s_strong.bin")
        for m, seed in ((4, 21), (8, 22)):
            self.check_array(m, x, seed, "real capture")

    def test_003_retune_mid_stream_is_followed(self):
        m = 4
        n = int(1.0 * FS)
        x = lte_reference(n, 5)
        rng = np.random.default_rng(31)
        g1, g2 = random_gains(rng, m), random_gains(rng, m)
        surv = scene(x, m, g1, 62.0, 108.0, rng, step_at=n // 2, gains_after=g2)
        clean, msgs = run_canceller(x, surv)
        cal = calibration.DirectPathCalibrator(m, SPACING, CARRIER_HZ, 62.0)
        before = None
        for msg in msgs:
            c = cal.update(msg)
            t = calibration.DirectPathEstimate.from_pmt(msg).time_s
            if t < 0.4:
                before = c
        self.assertTrue(before.valid)
        self.assertLess(np.max(np.abs(before.gains - g1 / g1[0])), 0.01)
        self.assertEqual(c.restarts, 1)
        self.assertTrue(c.valid, c.reason)
        err = np.max(np.abs(c.gains - g2 / g2[0]) / np.abs(g2 / g2[0]))
        self.assertLess(err, 0.01)
        snap = echo_snapshot(clean, x, n - int(0.3 * FS), n)
        est = aoa.AoaEstimator(m, SPACING, 0.0, CARRIER_HZ)
        fixed, raw = est.estimate(cal.apply(snap)), est.estimate(snap)
        print(f"retune at 0.5 s: {c.sub_cits} sub-CITs since the restart, max |g err| "
              f"{err:.2e}, echo 108 deg: uncalibrated {raw:.2f}, calibrated {fixed:.3f}")
        self.assertLess(abs(fixed - 108.0), 0.3)

    def test_004_endfire_and_weak_direct_path_are_flagged(self):
        x = lte_reference(int(0.3 * FS), 7)
        _, _, msgs, cal, c = self.calibrate(4, x, 41, enb_deg=8.0)
        self.assertTrue(cal.endfire)
        self.assertFalse(c.valid)
        self.assertEqual(c.reason, calibration.ENDFIRE)
        snap = np.arange(4) + 1j
        np.testing.assert_array_equal(cal.apply(snap), snap)  # not applied
        # the dominant lag is checked against the direct path's when it is known (1.3 here)
        for lag, used in ((1.3, len(msgs)), (9.0, 0)):
            c2 = calibration.DirectPathCalibrator(4, SPACING, CARRIER_HZ, 62.0,
                                                  expected_lag_samples=lag)
            for msg in msgs:
                c2.update(msg)
            self.assertEqual(c2.rejected, len(msgs) - used)
            self.assertEqual(c2.calibration.valid, used > 0)
        # 172 deg is endfire too (the other end); 30 deg is not
        self.assertTrue(calibration.DirectPathCalibrator(4, SPACING, CARRIER_HZ, 172).endfire)
        self.assertFalse(calibration.DirectPathCalibrator(4, SPACING, CARRIER_HZ, 30).endfire)
        # direct path 40 dB below the element noise: per-sub-CIT coefficient SNR ~4 dB
        # (24k estimation rows per sub-CIT: +44 dB)
        _, _, msgs, cal, c = self.calibrate(4, x, 42, signal_amp=1e-2, noise_power=1.0)
        self.assertFalse(c.valid)
        self.assertEqual(c.reason, calibration.WEAK)
        self.assertLess(np.median(c.coefficient_snr_db), 10.0)

    def test_005_from_geometry(self):
        # eNB 1 km along +y of a receiver whose array axis points along +x: broadside
        cal = calibration.DirectPathCalibrator.from_geometry(
            (0.0, 0.0), 0.0, (0.0, 1000.0), 4, SPACING, CARRIER_HZ)
        self.assertAlmostEqual(cal.enb_angle_from_axis_deg, 90.0)
        np.testing.assert_allclose(cal.steering, np.ones(4), atol=1e-12)


if __name__ == "__main__":
    prog = unittest.main(exit=False, verbosity=2)
    ok = prog.result.wasSuccessful()
    sys.exit(1 if not ok else SKIP_RETURN_CODE if qa_calibration.skipped_data else 0)
