#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The fusion track started from AoA on 4-element arrays.

The start triangulated from the first seconds' bearings is as uncertain as the triangulation
(metres to tens of metres along the axis where the bearings cross at a shallow angle); the EKF
starts with that covariance (start.aoa_start_covariance), not with a 1 m sigma that lets the
joint (Doppler, bearing) gate reject every later bearing of a start 14 m off.

Scene: the campaign's known-start-M4-01 (tests/data/known-start-M4-01.zip, its detection
cache: every detections message of the simulated recordings through main's canceller and
detector, ideal 4-element ULAs, 17 s, cond(D) 11.5; seed 2001). Truth: the scene's
trajectory (truth.csv), independent of the tracker.
"""

import json
import math
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "bench"))

import campaign  # noqa: E402
from gnuradio.bistatic.tracking.links import make_links  # noqa: E402
from gnuradio.bistatic import geometry  # noqa: E402
from gnuradio.bistatic.tracking.aoa import AoaEstimator  # noqa: E402
from gnuradio.bistatic.tracking.start import (aoa_start_covariance, correct_angle_deg,  # noqa: E402
                                              calibrated_max_cos, side_of_position,
                                              fit_bearing_bias, resolve_mirror)

SCENE = os.path.join(HERE, "data", "known-start-M4-01.zip")
# M4-phase-errors-00 (seed 5000) replayed with the arrays calibrated from the direct path:
# rx1's eNB 12.9 deg from its axis (endfire: not calibrated, its bearings at 10 deg), rx2's
# calibrated; rx1 sees the echo only from ~1 s on
CALIBRATED = os.path.join(HERE, "data", "M4-phase-errors-00-calibrated.zip")


def _receiver(name, x, axis_deg=0.0):
    """A 4-element array whose centre (where its bearings start) is at (x, 0)."""
    c = 1.5 * 0.081 * np.array([math.cos(math.radians(axis_deg)), math.sin(math.radians(axis_deg))])
    return dict(name=name, position_m=[x - c[0], -c[1]], illuminator_m=[x, -200.0],
                carrier_hz=1.85e9, num_elements=4, array=dict(spacing_m=0.081, axis_deg=axis_deg))


class test_start_covariance(unittest.TestCase):
    def test_crossing_bearings_by_hand(self):
        """Array centres at (0, 0) and (100, 0), axes along x, target at (50, 50): bearings 45 and
        135 deg cross at right angles, each 70.7 m long, theta 45 / 135 deg from the axis;
        across each bearing sigma = 70.71 m x 4 deg (rad) / sin 45 deg = 6.981 m, so the
        covariance is 6.981^2 I, plus the floor (1 m) squared."""
        links = make_links([_receiver("a", 0.0), _receiver("b", 100.0)])
        C = aoa_start_covariance(links, (50.0, 50.0), [4.0, 4.0], 1.0, 20.0)
        s = math.hypot(50, 50) * math.radians(4.0) / math.sin(math.radians(45.0))
        np.testing.assert_allclose(C, np.eye(2) * (s ** 2 + 1.0), atol=1e-9)
        # a 10 deg bearing (an uncalibrated array) on b: its axis 2.5x wider
        C = aoa_start_covariance(links, (50.0, 50.0), [4.0, 10.0], 1.0, 20.0)
        w = np.linalg.eigvalsh(C)
        np.testing.assert_allclose(np.sqrt(w - 1.0), [s, 2.5 * s], rtol=1e-9)

    def test_parallel_bearings_capped(self):
        """A target far along the receivers' baseline: both bearings along x, so nothing is
        known along x (the cap, 20 m) and across it the two rays' 1/sin(theta) growth is
        clipped at sin = 0.25: (150 m and 50 m) x 4 deg / 0.25 combined (13.2 m)."""
        links = make_links([_receiver("a", 0.0), _receiver("b", 100.0)])
        C = aoa_start_covariance(links, (150.0, 0.0), [4.0, 4.0], 1.0, 20.0)
        sa, sb = (r * math.radians(4.0) / 0.25 for r in (150.0, 50.0))
        cross = 1.0 / (1 / sa ** 2 + 1 / sb ** 2)
        np.testing.assert_allclose(C, np.diag([400.0 + 1.0, cross + 1.0]), atol=1e-6)


C_MPS = 299792458.0


def _bias_scene(phase_error_deg, gain_error_db, seed, duration_s=8.0, hop_s=0.05):
    """Two 4-element half-wavelength ULAs with random element phases and gains, a target on a
    curved path at 60-110 m: per hop each array's angle from its axis, estimated (beamscan)
    from the plane wave's snapshot g_m exp(j 2 pi m d cos(theta) / lambda) plus noise, theta
    from the geometry (seen from the array centre); the Doppler from the bistatic path
    length's rate (finite differences of |p - tx| + |p - centre|) plus 0.05 Hz noise. Returns (links, t, measured theta, Doppler,
    true theta, true positions)."""
    rng = np.random.default_rng(seed)
    f_c = 1.85e9
    lam = C_MPS / f_c
    d = lam / 2
    rxs = [dict(name="a", position_m=[0.0, 0.0], illuminator_m=[60.0, -250.0], carrier_hz=f_c,
                num_elements=4, array=dict(spacing_m=d, axis_deg=-10.0)),
           dict(name="b", position_m=[120.0, 10.0], illuminator_m=[250.0, -120.0],
                carrier_hz=f_c, num_elements=4, array=dict(spacing_m=d, axis_deg=35.0))]
    links = make_links(rxs)
    t = np.arange(0.0, duration_s + 1e-9, hop_s)

    def pos(tt):
        return np.stack([50.0 + 4.0 * tt + 6.0 * np.sin(0.7 * tt),
                         70.0 + 3.0 * tt - 8.0 * np.cos(0.5 * tt)], axis=-1)
    P = pos(t)
    th_true = np.zeros((len(t), 2))
    th_meas = np.zeros((len(t), 2))
    F = np.zeros((len(t), 2))
    for i, (r, l) in enumerate(zip(rxs, links)):
        # the bearing and the Doppler of a ULA belong to its centre
        rx, tx = l.aoa_rx, np.asarray(r["illuminator_m"])
        axis = r["array"]["axis_deg"]
        g = (10 ** (rng.uniform(-gain_error_db, gain_error_db, 4) / 20)
             * np.exp(1j * np.radians(rng.uniform(-phase_error_deg, phase_error_deg, 4))))
        g /= g[0]
        est = AoaEstimator(4, d, axis, f_c)
        for k, p in enumerate(P):
            ang = math.degrees(math.atan2(p[1] - rx[1], p[0] - rx[0])) - axis
            th = abs((ang + 180.0) % 360.0 - 180.0)
            th_true[k, i] = th
            x = g * np.exp(2j * np.pi * np.arange(4) * d * math.cos(math.radians(th)) / lam)
            x += 0.01 * (rng.standard_normal(4) + 1j * rng.standard_normal(4))
            th_meas[k, i] = est.estimate(x)
        dt = 1e-3
        for k, tt in enumerate(t):
            path = [np.linalg.norm(q - tx) + np.linalg.norm(q - rx)
                    for q in (pos(tt - dt / 2), pos(tt + dt / 2))]
            F[k, i] = -(path[1] - path[0]) / dt / lam + 0.05 * rng.standard_normal()
    return links, t, th_meas, F, th_true, P


class test_bearing_bias(unittest.TestCase):
    def test_phase_errors_removed_by_the_doppler(self):
        """Element phase errors up to 20 deg (and 1 dB gains) bias each 4-element bearing by a
        constant cos(theta) offset (seed 7: -0.87 and +0.10 deg): the start from AoA is 1.78 m
        off. The offsets fitted from the Doppler (start.fit_bearing_bias) are the measured
        ones within 0.002 (0.1 deg; 0.0008 and 0.0015), the bearings corrected with them
        within 0.15 deg of the truth (0.06, 0.09), and the start from the corrected bearings
        0.16 m off (without the fit the start fails the 0.3 m bound: 1.78 m)."""
        links, t, th, F, th_true, P = _bias_scene(20.0, 1.0, seed=7)
        measured = np.median(np.cos(np.radians(th)) - np.cos(np.radians(th_true)), axis=0)
        self.assertGreater(np.max(np.abs(measured)), 0.01)  # the errors do bias the bearings
        sides, start, _, _ = resolve_mirror(links, t, th, F)
        before = np.linalg.norm(start - P[0])
        self.assertGreater(before, 0.5)
        fit = fit_bearing_bias(links, t, th, F, sides, start)
        np.testing.assert_allclose(fit.cos_offset, measured, atol=0.002)
        thc = np.stack([correct_angle_deg(th[:, i], fit.cos_offset[i]) for i in range(2)], axis=1)
        self.assertLess(np.max(np.abs(np.median(thc - th_true, axis=0))), 0.15)
        _, start2, _, _ = resolve_mirror(links, t, thc, F, sides=sides)
        self.assertLess(np.linalg.norm(start2 - P[0]), 0.3, (before, start2, P[0]))

    def test_known_start_pins_the_bias(self):
        """With the start known (the Doppler track not moved), both arrays' offsets are the
        measured ones within 0.001 on four random arrays (seeds 1, 2, 3, 7; biases up to
        3.1 deg; the largest miss 0.0006); aligned arrays: 0."""
        for seed in (1, 2, 3, 7):
            links, t, th, F, th_true, P = _bias_scene(20.0, 1.0, seed=seed)
            measured = np.median(np.cos(np.radians(th)) - np.cos(np.radians(th_true)), axis=0)
            sides = [side_of_position(P[0], l) for l in links]
            fit = fit_bearing_bias(links, t, th, F, sides, P[0], start_time_s=t[0])
            np.testing.assert_allclose(fit.cos_offset, measured, atol=0.001, err_msg=str(seed))
        links, t, th, F, th_true, P = _bias_scene(0.0, 0.0, seed=3)
        sides = [side_of_position(P[0], l) for l in links]
        fit = fit_bearing_bias(links, t, th, F, sides, P[0], start_time_s=t[0])
        self.assertEqual(list(fit.cos_offset), [0.0, 0.0])

    def test_calibrated_range(self):
        """A calibrated 4-element half-wavelength array's elements are within 3 deg
        (calibration.MIN_CORRECTION_DEG): the end elements 3 deg off either way are a slope
        of 2 deg per element, cos(theta) off by (2 deg in rad) / pi = 0.01111; a bias beyond
        it (seed 2's 0.049) is not fitted into it: the offsets come back 0, not clipped."""
        links, t, th, F, th_true, P = _bias_scene(20.0, 1.0, seed=2)
        self.assertAlmostEqual(calibrated_max_cos(links[0]), math.radians(2.0) / math.pi, 6)
        sides = [side_of_position(P[0], l) for l in links]
        fit = fit_bearing_bias(links, t, th, F, sides, P[0], max_cos=[0.0111, 0.0111],
                               start_time_s=t[0])
        self.assertEqual(list(fit.cos_offset), [0.0, 0.0])
        fit = fit_bearing_bias(links, t, th, F, sides, P[0], max_cos=[0.08, 0.0111],
                               start_time_s=t[0])
        self.assertAlmostEqual(fit.cos_offset[0], -0.0486, delta=0.001)

    def test_aligned_arrays_left_alone(self):
        """Aligned arrays (no phase or gain errors): nothing to remove, the offsets stay 0
        (what the Doppler track's own error is must not become a bias)."""
        links, t, th, F, th_true, P = _bias_scene(0.0, 0.0, seed=3)
        sides, start, _, _ = resolve_mirror(links, t, th, F)
        fit = fit_bearing_bias(links, t, th, F, sides, start)
        self.assertLess(np.max(np.abs(fit.cos_offset)), 0.001, fit)


class test_fusion_from_aoa(unittest.TestCase):
    def test_known_start_m4_01(self):
        """Fusion from AoA: p90 under 0.5 m (0.224 m; 52.6 m with the start's 1 m sigma, the
        track lost 40-54 m off from 2 s on); the start from AoA is itself 13.1 m off (1.1
        sigma of the triangulation along its weak axis, 11.5 m), the AoA-only track 0.94 m
        p90. With the known start: 0.094 m."""
        with tempfile.TemporaryDirectory() as out:
            info = campaign.retrack_scene(SCENE, out, methods=("fusion", "aoa"))
        res = {(r["method"], r["start"]): r for r in info["results"]}
        fusion = res[("fusion", "aoa")]
        self.assertLess(fusion["p90_m"], 0.5, json.dumps(fusion))
        self.assertLess(res[("fusion", "scenario")]["p90_m"], 0.15)

    def test_rejected_bearings_bring_a_lost_track_back(self):
        """Known start, calibrated detections: fusion p90 3.7 m; with the bearings the joint
        gate rejected dropped (Doppler alone, flag aoa_inconsistent) the track left by 15 m
        in the first second and never came back (17.6 m)."""
        with tempfile.TemporaryDirectory() as out:
            info = campaign.retrack_scene(CALIBRATED, out, methods=("fusion",))
        res = {(r["method"], r["start"]): r for r in info["results"]}
        self.assertLess(res[("fusion", "scenario")]["p90_m"], 6.0)
        self.assertLess(res[("fusion", "aoa")]["p90_m"], 2.5)


if __name__ == "__main__":
    unittest.main()
