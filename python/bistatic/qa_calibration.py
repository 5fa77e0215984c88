#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Array calibration from the direct path: the real canceller block in a flowgraph.

Tests 001-005: signals built here with numpy: a ULA with random element phases (up to 180
deg) and gains (0-2 dB) sees the direct path from a known angle (fractional delay), a
static clutter path and a moving echo from other angles. The truth is the gains the
test drew and the echo's angle; the echo's snapshot is its CAF cell computed here on
the canceller's cleaned output, and its angle comes from aoa.AoaEstimator (beamscan).

Tests 006-008: end to end as `gr-bistatic track` runs it: a scene simulated (scene.py) with
random element phases (0-20 deg) and gains (0-2 dB) injected into one receiver's array, its
recording replayed through receiver_chain (canceller -> direct_path_calibrator -> detector's
detections); the estimated gains against the injected ones, the detections' bearings against
the angle of the scene's target, and the other receiver, with its eNB near endfire, flagged.
"""

import math
import os
import unittest

import numpy as np
import pmt
from gnuradio import blocks, gr

from gnuradio.bistatic import calibration, lte, lte_capture, multicit_canceller
from gnuradio.bistatic.testing import main, needs_shared_data, shared_data_dir
from gnuradio.bistatic.tracking import aoa

FS = 1.92e6
CARRIER_HZ = 1.86e9
LAMBDA = 299792458.0 / CARRIER_HZ
SPACING = LAMBDA / 2
CIT_S = 0.05
ECHO_DELAY, ECHO_DOPPLER_HZ = 30, 40.0
CAPTURE = "f1860_s1.92_g0_1s_strong.bin"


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
    _, iq = lte_capture.read_capture(os.path.join(shared_data_dir(), CAPTURE))
    x = iq[:n].astype(complex)
    x -= x.mean()
    return (x / math.sqrt(np.mean(np.abs(x) ** 2))).astype(np.complex64)


class qa_calibration(unittest.TestCase):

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

    @needs_shared_data(CAPTURE)
    def test_002_real_capture(self):
        x = capture_reference(int(0.6 * FS))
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
        # eNB 1 km along +y of the centre of an array (element 0 at the origin) whose axis
        # points along +x: broadside
        c = 1.5 * SPACING
        cal = calibration.DirectPathCalibrator.from_geometry(
            (0.0, 0.0), 0.0, (c, 1000.0), 4, SPACING, CARRIER_HZ)
        self.assertAlmostEqual(cal.enb_angle_from_axis_deg, 90.0)
        np.testing.assert_allclose(cal.steering, np.ones(4), atol=1e-12)
        # an eNB 20 m away: its direction from the array centre, what the elements' phase
        # slope measures (tracking/links.py Link.aoa_rx), not from element 0 (0.3 deg off)
        cal = calibration.DirectPathCalibrator.from_geometry(
            (0.0, 0.0), 0.0, (10.0, 17.0), 4, SPACING, CARRIER_HZ)
        self.assertAlmostEqual(cal.enb_angle_from_axis_deg,
                               math.degrees(math.atan2(17.0, 10.0 - c)), places=9)


# ---- end to end: a simulated scene through receiver_chain ------------------------------------
SCENE_S = 2.0


def simulate_scene(folder, illuminator, seed):
    """Two receivers, 4-element half-wavelength ULAs along +x. rx1: element phases uniform in
    0-20 deg and gains in 0-2 dB (drawn from seed), its eNB 143 deg from the axis; rx2 ideal,
    its eNB 4.3 deg from the axis (endfire). A target 40 m in front of rx1 at 4 m/s. Static
    clutter 3-6 us after the direct path (outside the canceller's +-2-lag fit around it)."""
    from gnuradio.bistatic import scene as S, simulate
    rng = np.random.default_rng(seed)
    ph = rng.uniform(0, 20, 4)
    gdb = rng.uniform(0, 2, 4)
    sites = [S.ReceiverSite("rx1", (0.0, 0.0), (-200.0, 150.0), CARRIER_HZ, 4, axis_deg=0.0,
                            phase_errors_deg=tuple(ph), gain_errors_db=tuple(gdb)),
             S.ReceiverSite("rx2", (60.0, 0.0), (460.0, 30.0), 1.84e9, 4, axis_deg=0.0,
                            cell_id=86)]
    traj = S.WaypointTrajectory([(-6.0, 40.0), (6.0, 44.0)], 4.0, turn_s=0.0)
    sc = S.Scene(receivers=sites, target=traj, duration_s=SCENE_S, target_rcs_m2=0.3,
                 clutter_delay_us=(3.0, 6.0), name="calibration")
    yml = simulate.simulate(scene=sc, out_dir=folder, sample_rate_hz=FS, seed=seed,
                            illuminator=illuminator, datatype="cf32_le")
    return sc, yml


def run_chains(yml):
    """Both receivers' receiver_chain (calibration on): their calibrators and detections."""
    from gnuradio.bistatic import detection
    from gnuradio.bistatic.receiver_chain import receiver_chain
    tb = gr.top_block()
    out = {}
    for name in ("rx1", "rx2"):
        chain = receiver_chain(yml, name, calibrate=True)
        dbg = blocks.message_debug()
        tb.msg_connect(chain, "detections", dbg, "store")
        out[name] = (chain, dbg)
    tb.run()
    return {n: (c.calibrator, [detection.from_pmt(d.get_message(i))
                               for i in range(d.num_messages())]) for n, (c, d) in out.items()}


def bearing_errors(sc, site, dets, calibrated):
    """Per hop, the angle of the detection nearest the truth Doppler minus the target's true
    angle from the axis (deg), and the hand prediction of the bias uncalibrated element
    phases phi_m give: a beamscan peak moves by the |g_m|^2-weighted least-squares slope of
    phi_m over m, d psi = sum w (m - mbar) phi_m / sum w (m - mbar)^2 (mbar the weighted mean),
    and psi = 2 pi d cos(theta) / lambda, so d theta = -d psi / (2 pi d / lambda sin theta)."""
    est = aoa.AoaEstimator(site.num_elements, site.spacing_m, site.axis_deg, site.carrier_hz)
    m = np.arange(site.num_elements)
    g = site.element_gain if site.element_gain is not None else np.ones(site.num_elements)
    w = np.abs(g) ** 2
    mbar = np.sum(w * m) / np.sum(w)
    phi = np.angle(g / g[0])
    slope = np.sum(w * (m - mbar) * phi) / np.sum(w * (m - mbar) ** 2)
    kd = 2 * math.pi * site.spacing_m / site.wavelength_m
    err, pred = [], []
    for d in dets:
        if not d.valid or not d.count or "eos" in d.flags or d.array_calibrated is not calibrated:
            continue
        f_true = sc.truth_doppler_hz(np.array([d.time_s]))[site.name][0]
        k = int(np.argmin(np.abs(d.doppler_hz - f_true)))
        if abs(d.doppler_hz[k] - f_true) > 1.0:
            continue
        p = sc.target.position(np.array([d.time_s]))[0]
        th = float(aoa.true_angle_from_axis_deg(p, site.array_centre_m, site.axis_deg))
        err.append(est.estimate(d.snapshots[k]) - th)
        pred.append(-math.degrees(slope / (kd * math.sin(math.radians(th)))))
    return np.array(err), np.array(pred)


class qa_calibration_end_to_end(unittest.TestCase):
    """The receiver_chain's calibrator on simulated recordings, against the scene's truth."""

    def check_scene(self, illuminator, seed, label):
        import tempfile
        with tempfile.TemporaryDirectory() as folder:
            sc, yml = simulate_scene(folder, illuminator, seed)
            res = run_chains(yml)
        site1, site2 = sc.receivers
        cal1, dets1 = res["rx1"]
        c = cal1.calibrator.calibration
        self.assertTrue(c.valid, c.reason)
        truth = site1.element_gain / site1.element_gain[0]
        phase_err = np.degrees(np.angle(c.gains / truth))
        gain_err_db = 20 * np.log10(np.abs(c.gains) / np.abs(truth))
        # noise: 52 dB direct path per element, ~44 dB of estimation gain per sub-CIT, 8
        # sub-CITs: 1e-4 rad; the bound is the clutter's sinc tails (Boost t11: 0.15 deg with
        # clutter 25 dB down 7 samples away; here 15-35 dB down, 6-12 samples away)
        self.assertLess(np.max(np.abs(phase_err)), 0.5, (label, phase_err))
        self.assertLess(np.max(np.abs(gain_err_db)), 0.1, (label, gain_err_db))
        # every hop is marked; calibrated from the first valid calibration on: min_sub_cits
        # (3) sub-CITs of 0.25 s, the third centred at 0.625 s, and the hops centred after it
        hops = [d for d in dets1 if "eos" not in d.flags]
        marks = [d.array_calibrated for d in hops]
        self.assertTrue(all(m is not None for m in marks))
        first = marks.index(True)
        self.assertTrue(all(marks[first:]), marks)
        self.assertLess(hops[first].time_s, 0.625 + 0.05 + 0.01)
        # bearings: uncalibrated they would carry the predicted bias; calibrated, the residual
        # element phase error (< 0.5 deg) moves psi by at most 0.5 deg x sum|m - mbar| /
        # sum (m - mbar)^2 = 0.4 deg, theta by 0.4 / (pi sin theta) = 0.13 deg at 80-90 deg
        err, pred = bearing_errors(sc, site1, dets1, True)
        self.assertGreater(len(err), 10)
        bound = math.degrees(math.radians(0.5) * 4.0 / 5.0 / (math.pi * math.sin(math.radians(78))))
        print(f"{label}: phases err {np.round(phase_err, 3)} deg, gains err "
              f"{np.round(gain_err_db, 3)} dB; echo bearing error median "
              f"{np.median(err):+.3f} deg calibrated (bound {bound:.3f}), uncalibrated bias "
              f"predicted {np.median(pred):+.3f} deg; {len(err)} hops")
        self.assertLess(abs(np.median(err)), bound + 0.05)
        self.assertGreater(abs(np.median(pred)), 3 * (bound + 0.05))
        # rx2: eNB at endfire, flagged once and never applied
        cal2, dets2 = res["rx2"]
        self.assertTrue(cal2.calibrator.endfire)
        self.assertEqual(cal2.calibrator.calibration.reason, calibration.ENDFIRE)
        self.assertTrue(all(d.array_calibrated is False for d in dets2 if "eos" not in d.flags))
        self.assertEqual(cal2.calibrated_hops, 0)
        return err, pred

    def test_006_synthetic_illuminator(self):
        self.check_scene("synthetic", 5, "synthetic LTE")

    @needs_shared_data(CAPTURE)
    def test_007_real_capture_illuminator(self):
        self.check_scene("capture:" + os.path.join(shared_data_dir(), CAPTURE), 7,
                         "real capture")

    def test_008_uncalibrated_bias_is_the_predicted_one(self):
        """receiver_chain(calibrate=False) on the same kind of scene: the bearings carry the
        bias the injected phases predict (so test 006 measures the calibration, not luck)."""
        import tempfile
        from gnuradio.bistatic import detection
        from gnuradio.bistatic.receiver_chain import receiver_chain
        with tempfile.TemporaryDirectory() as folder:
            sc, yml = simulate_scene(folder, "synthetic", 5)
            tb = gr.top_block()
            chain = receiver_chain(yml, "rx1", calibrate=False)
            self.assertIsNone(chain.calibrator)
            dbg = blocks.message_debug()
            tb.msg_connect(chain, "detections", dbg, "store")
            tb.run()
            dets = [detection.from_pmt(dbg.get_message(i)) for i in range(dbg.num_messages())]
            # the scenario's processing.direct_path_calibrator reaches the calibrator: rx2's
            # eNB at 4.3 deg is no longer "endfire" with a 3 deg limit
            import dataclasses
            from gnuradio.bistatic.scenario import read_scenario
            scn = read_scenario(yml)
            scn = dataclasses.replace(scn, processing={
                "direct_path_calibrator": {"min_angle_from_axis_deg": 3.0}})
            cal = receiver_chain(scn, "rx2", calibrate=True).calibrator.calibrator
            self.assertEqual(cal.min_angle_from_axis_deg, 3.0)
            self.assertFalse(cal.endfire)
        self.assertTrue(all(d.array_calibrated is None for d in dets))
        err, pred = bearing_errors(sc, sc.receivers[0], dets, None)
        print(f"uncalibrated: bearing error median {np.median(err):+.3f} deg, predicted "
              f"{np.median(pred):+.3f} deg")
        self.assertLess(abs(np.median(err) - np.median(pred)), 0.1)


class qa_calibrator_block(unittest.TestCase):
    """direct_path_calibrator's message handling, on hand-made messages."""

    M, ENB_DEG = 4, 62.0

    def messages(self, gains):
        """(direct_path messages of sub-CITs centred at 0.25 k s, detections at 0.05 k s)."""
        a = steer(self.ENB_DEG, self.M)
        dps = []
        for k in range(1, 9):
            d = pmt.make_dict()
            for key, v in (("time_s", pmt.from_double(0.25 * k)),
                           ("offset", pmt.from_uint64(int(0.25 * k * FS))),
                           ("coefficients", pmt.init_c32vector(self.M, (gains * a).tolist())),
                           ("std_error", pmt.init_f32vector(self.M, [1e-3] * self.M)),
                           ("misfit", pmt.init_f32vector(self.M, [0.0] * self.M))):
                d = pmt.dict_add(d, pmt.intern(key), v)
            dps.append(d)
        from gnuradio.bistatic import detection
        from gnuradio.bistatic.tracking.records import Detections
        dets = [detection.to_pmt(Detections(
            "rx1", 0.05 * k + 0.0018, k, True, (), np.array([40.0]), np.array([1.0]),
            np.array([0.5]), np.array([20.0]), np.array([30], np.int32), 40.0, 1.0,
            (gains * steer(108.0, self.M))[None, :].astype(np.complex64)))
            for k in range(4, 40)]
        return dps, dets

    def run_block(self, order):
        # the eNB ENB_DEG from the axis seen from the array centre (the calibrator's reference)
        c = 0.5 * (self.M - 1) * SPACING
        blk = calibration.direct_path_calibrator(self.M, SPACING, CARRIER_HZ, (0.0, 0.0), 0.0,
                                                 (c + math.cos(math.radians(self.ENB_DEG)),
                                                  math.sin(math.radians(self.ENB_DEG))))
        out = []
        blk.message_port_pub = lambda port, msg: out.append(msg)
        for kind, msg in order:
            (blk.handle_direct_path if kind == "dp" else blk.handle_detections)(msg)
        blk._release(everything=True)
        from gnuradio.bistatic import detection
        return blk, [detection.from_pmt(m) for m in out]

    def test_hops_take_the_calibration_of_their_time_in_any_order(self):
        rng = np.random.default_rng(3)
        gains = random_gains(rng, self.M)
        dps, dets = self.messages(gains)
        # the canceller first, then the detector; and all detections before any direct path
        _, a = self.run_block([("dp", m) for m in dps] + [("det", m) for m in dets])
        blk, b = self.run_block([("det", m) for m in dets] + [("dp", m) for m in dps])
        self.assertEqual(len(a), len(dets))
        self.assertEqual([d.time_s for d in a], [d.time_s for d in b])
        for x, y in zip(a, b):
            self.assertEqual(x.array_calibrated, y.array_calibrated)
            np.testing.assert_array_equal(x.snapshots, y.snapshots)
        # valid from the third sub-CIT (0.75 s) on; the hops before it (settling) waited for
        # it and took it (the gains of the whole tune): every hop calibrated, its snapshot the
        # ideal steering vector times g_0 (gains relative to element 0)
        for d in a:
            self.assertTrue(d.array_calibrated, d.time_s)
            np.testing.assert_allclose(d.snapshots[0], steer(108.0, self.M) * gains[0],
                                       atol=1e-5)
        self.assertEqual(blk.calibrated_hops + blk.uncalibrated_hops, len(dets))

    def test_disabled_or_one_element_passes_through(self):
        for kw in (dict(enabled=False), dict(num_elements=1)):
            args = dict(num_elements=self.M, spacing_m=SPACING, carrier_hz=CARRIER_HZ,
                        receiver_m=(0.0, 0.0), axis_deg=0.0, illuminator_m=(0.0, 100.0))
            args.update(kw)
            blk = calibration.direct_path_calibrator(**args)
            out = []
            blk.message_port_pub = lambda port, msg: out.append(msg)
            dps, dets = self.messages(np.ones(self.M, complex))
            blk.handle_direct_path(dps[0])
            blk.handle_detections(dets[0])
            self.assertIsNone(blk.calibrator)
            self.assertTrue(pmt.equal(out[0], dets[0]))  # unchanged, no array_calibrated

    def test_uncalibrated_bearing_weighs_as_its_sigma(self):
        """The fusion EKF takes an AoA measurement's own sigma_deg: one bearing update shrinks
        the cross-range variance P as 1 / (1/P + 1/(r sigma)^2) (range r, broadside)."""
        from gnuradio.bistatic.tracking.fusion import FusionEKF
        from gnuradio.bistatic.tracking.links import make_links
        from gnuradio.bistatic.tracking.records import AoaMeasurement
        rxs = [dict(name="rx1", position_m=[0.0, 0.0], illuminator_m=[-100.0, 50.0],
                    carrier_hz=CARRIER_HZ, num_elements=4,
                    array=dict(spacing_m=SPACING, axis_deg=0.0)),
               dict(name="rx2", position_m=[60.0, 0.0], illuminator_m=[200.0, 60.0],
                    carrier_hz=CARRIER_HZ, num_elements=1, array=None)]
        links = make_links(rxs)
        for sigma, expect_deg in ((math.nan, 4.0), (10.0, 10.0)):
            ekf = FusionEKF(links, [1, 1], aoa_sigma_deg=4.0)
            # broadside of the array centre (bearings are rays from it)
            ekf.start(0.0, (1.5 * SPACING, 50.0), 2.0, (0.0, 0.0), 1.0)
            ekf.step(0.0, [AoaMeasurement(0, 90.0, 0.0, sigma)])
            r = 50.0 * math.radians(expect_deg)
            self.assertAlmostEqual(ekf.P[0, 0], 1 / (1 / 4.0 + 1 / r ** 2), places=9)
            self.assertAlmostEqual(ekf.P[1, 1], 4.0, places=9)  # along the bearing: no news

    def test_replay_result_names_uncalibrated_arrays(self):
        """What `gr-bistatic track` prints (the calibrators' log is below its log level)."""
        from gnuradio.bistatic.replay import ReplayResult
        endfire = calibration.DirectPathCalibrator(4, SPACING, CARRIER_HZ, 12.9).calibration
        fine = calibration.DirectPathCalibrator(4, SPACING, CARRIER_HZ, 62.0).calibration
        r = ReplayResult(1.0, 1.0, [0], False, {}, {}, {}, 0.0, None,
                         {"rx1": (0, 306, endfire), "rx2": (300, 6, fine)})
        self.assertEqual(r.calibration_notes(), [
            "rx1: array not calibrated (endfire, eNB 12.9 deg from the axis) for 306 of 306 "
            "hops: its bearings were down-weighted"])

    def test_engine_gives_uncalibrated_hops_their_sigma(self):
        """The tracker engine: hops of a time the calibrator marked array_calibrated False get
        uncalibrated_aoa_sigma_deg, calibrated ones and receivers without a calibrator NaN."""
        from gnuradio.bistatic.tracking.engine import Tracker
        from gnuradio.bistatic.tracking.records import Detections
        rxs = [dict(name=n, position_m=p, illuminator_m=e, carrier_hz=CARRIER_HZ,
                    num_elements=4, array=dict(spacing_m=SPACING, axis_deg=0.0))
               for n, p, e in (("rx1", [0.0, 0.0], [-100.0, 50.0]),
                               ("rx2", [60.0, 0.0], [200.0, 60.0]))]
        trk = Tracker(rxs, "fusion", (10.0, 40.0), 0.05, uncalibrated_aoa_sigma_deg=12.0)
        for k in range(40):
            t = 0.25 + 0.05 * k
            trk.push(Detections("rx1", t, k, array_calibrated=t >= 1.0))
            trk.push(Detections("rx2", t, k))
        self.assertEqual(trk._bias_sigma_deg(0, 0.5), 12.0)
        self.assertTrue(math.isnan(trk._bias_sigma_deg(0, 1.2)))
        self.assertTrue(math.isnan(trk._bias_sigma_deg(1, 0.5)))


if __name__ == "__main__":
    main()
