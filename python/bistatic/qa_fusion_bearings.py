#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The fusion EKF's bearing model (fusion.FusionEKF): the bias state as a cos(theta) offset,
and an uncalibrated array's bias from its element phases measured on the echo. The geometry is
by hand: two 4-element half-wavelength ULAs on the x axis, Doppler from the exact bistatic path
length's rate to the array centre, bearings from atan2 of the drone seen from the centre, the
element snapshots from each element's exact path length (not the tracker's steering model)."""

import math

import numpy as np
from gnuradio import gr_unittest

from gnuradio.bistatic.tracking import aoa
from gnuradio.bistatic.tracking.fusion import FusionEKF
from gnuradio.bistatic.tracking.links import make_links
from gnuradio.bistatic.tracking.records import AoaMeasurement, DopplerMeasurement

C_MPS = 299792458.0
HOP_S = 0.05


def receivers():
    out = []
    for name, rx, tx, fc in (("rx1", [0.0, 0.0], [-140.0, 145.0], 1.85e9),
                             ("rx2", [40.0, 0.0], [230.0, -100.0], 1.87e9)):
        out.append({"name": name, "position_m": rx, "illuminator_m": tx, "carrier_hz": fc,
                    "num_elements": 4,
                    "array": {"spacing_m": C_MPS / fc / 2, "axis_deg": 0.0}})
    return out


def elements(r):
    """Element positions (axis along x): element m at m * spacing."""
    d = r["array"]["spacing_m"]
    return [np.asarray(r["position_m"], float) + np.array([m * d, 0.0])
            for m in range(r["num_elements"])]


def centre(r):
    return np.mean(elements(r), axis=0)


def doppler_hz(r, p, v):
    """-(d/dt)(|p - tx| + |p - centre|) / lambda, by central differences of the path length."""
    tx, c = np.asarray(r["illuminator_m"], float), centre(r)
    path = [np.linalg.norm(q - tx) + np.linalg.norm(q - c) for q in (p - v * 1e-3, p + v * 1e-3)]
    return -(path[1] - path[0]) / 2e-3 / (C_MPS / r["carrier_hz"])


def angle_from_axis_deg(r, p):
    d = p - centre(r)
    return math.degrees(math.atan2(d[1], d[0]))     # axis 0, the drone at y > 0


def snapshot(r, p, phases_rad=None):
    """The echo at each element, from its exact path length to p (plane wave or not)."""
    lam = C_MPS / r["carrier_hz"]
    x = np.array([np.exp(-2j * math.pi * np.linalg.norm(p - e) / lam) for e in elements(r)])
    return x * np.exp(1j * np.asarray(phases_rad)) if phases_rad is not None else x


def flight(t):
    """A pass in front of both arrays, 30-45 m out: 6 m/s east, curving (theta 40-140 deg)."""
    p = np.array([-15.0 + 6.0 * t, 35.0 + 8.0 * math.sin(0.4 * t)])
    v = np.array([6.0, 3.2 * math.cos(0.4 * t)])
    return p, v


def ekf(links, **kw):
    args = dict(accel_mps2=3.0, doppler_sigma_hz=0.5, aoa_sigma_deg=1.0,
                aoa_bias_sigma_deg=1.0, aoa_bias_walk_deg=0.05)
    args.update(kw)
    return FusionEKF(links, [1, 1], **args)


class qa_fusion_bearings(gr_unittest.TestCase):

    def test_bias_is_a_cos_offset(self):
        """A phase slope across the elements shifts cos(theta) by a constant c: the bearings
        are acos(cos(theta) + c), c = +1 deg at rx1 and -0.8 deg at rx2 (rad at broadside),
        the angle errors 1/sin(theta) of that (1.6 deg at 40 deg). The flight sweeps theta
        40-140 deg at both arrays over 12 s, known start (0.05 m), Doppler with 0.02 Hz of
        noise, bearings with 0.05 deg. The EKF's bias state as that offset explains every
        angle with one number: the smoothed track within 0.06 m of the flight (0.02); as an
        offset of the angle itself (what a random walk of 0.05 deg/sqrt(s) has to follow),
        the changing error pulls it to 0.1-0.2 m."""
        rec = receivers()
        links = make_links(rec)
        offsets = [math.radians(1.0), math.radians(-0.8)]
        rng = np.random.default_rng(5)
        f = ekf(links)
        p0, v0 = flight(0.0)
        f.start(0.0, p0, 0.05, v0, 6.0)
        truth, thetas = [], []
        for k in range(1, 241):
            t = HOP_S * k
            p, v = flight(t)
            meas = []
            for i, r in enumerate(rec):
                meas.append(DopplerMeasurement(i, doppler_hz(r, p, v) + rng.normal(0, 0.02)))
                th = angle_from_axis_deg(r, p)
                thetas.append(th)
                c = math.cos(math.radians(th)) + offsets[i]
                meas.append(AoaMeasurement(i, math.degrees(math.acos(c)) + rng.normal(0, 0.05)))
            f.step(t, meas)
            truth.append(p)
        self.assertLess(min(thetas), 45.0)
        self.assertGreater(max(thetas), 130.0)
        e = np.linalg.norm(FusionEKF.rts(f.hist)[:, :2] - np.array(truth), axis=1)
        self.assertLess(e.max(), 0.06, e.max())
        # the bias states are the offsets, to a tenth of a degree
        for i, b in f.bias_index.items():
            self.assertAlmostEqual(math.degrees(f.x[b]), math.degrees(offsets[i]), delta=0.1)

    def _aligned_uncalibrated(self, set_from_phases, start_error_m, n_hops=200,
                              calibrated_after_s=None, cos_offset_removed=0.0):
        """Two aligned arrays the tracker treats as not calibrated (every bearing with a sigma
        of its own, 1 deg), their phase monitors fed the echo's exact element snapshots;
        bearings unbiased with 0.1 deg of noise; the start start_error_m off, known to 0.5 m."""
        rec = receivers()
        links = make_links(rec)
        monitors = [aoa.PhaseErrorMonitor(l.estimator) for l in links]
        for l in links:
            l.cos_offset_removed = cos_offset_removed
        if not set_from_phases:
            for l in links:
                l.estimator.phase_error_monitor = None
        rng = np.random.default_rng(7)
        f = ekf(links)
        p0, v0 = flight(0.0)
        f.start(0.0, p0 + np.array([start_error_m, 0.0]), 0.5, v0, 6.0)
        truth, bias_var = [], []
        for k in range(1, n_hops + 1):
            t = HOP_S * k
            p, v = flight(t)
            meas = []
            for i, (r, l) in enumerate(zip(rec, links)):
                th = angle_from_axis_deg(r, p)
                monitors[i].push(snapshot(r, p), th)
                meas.append(DopplerMeasurement(i, doppler_hz(r, p, v) + rng.normal(0, 0.02)))
                cal = calibrated_after_s is not None and t >= calibrated_after_s
                meas.append(AoaMeasurement(i, th + rng.normal(0, 0.1), 0.0,
                                           math.nan if cal else 1.0))
            f.step(t, meas)
            truth.append(p)
            bias_var.append([f.P[b, b] for b in f.bias_index.values()])
        e = np.linalg.norm(FusionEKF.rts(f.hist)[:, :2] - np.array(truth), axis=1)
        return e, np.degrees(np.sqrt(np.array(bias_var)))

    def test_aligned_uncalibrated_array_fixes_the_position(self):
        """Aligned elements measured on the echo (no phase error beyond the plane wave: the
        bias their phases imply is ~0) leave the bearings nothing to be biased by: after 2 s
        of uncalibrated bearings the bias is that (the echo's element phases), so the
        bearings fix the absolute position. A start 0.4 m off (known to 0.5 m) is pulled in:
        the smoothed track within 0.1 m after 5 s (0.02). With the bias from its 1-deg prior
        (the state as a calibrated array's), the bearings say mostly how the position
        changes and half the start's offset stays (0.2 m)."""
        e, sig = self._aligned_uncalibrated(True, 0.4)
        self.assertLess(e[100:].max(), 0.1, e[100:].max())
        self.assertLess(sig[-1].max(), 0.05)
        e_prior, sig_prior = self._aligned_uncalibrated(False, 0.4)
        self.assertGreater(e_prior[100:].max(), 0.15, e_prior[100:].max())
        self.assertGreater(sig_prior[-1].min(), 0.1)   # the flight's curve tells it 0.2-0.3

    def test_uncalibrated_bias_does_not_walk_and_reopens_on_calibration(self):
        """The raw element phases of an uncalibrated array are fixed: once set from them its
        bias sigma does not grow (no random walk); the array becoming calibrated (gains divided
        in, bearings without a sigma of their own) re-opens it by the prior (1 deg), since the
        calibration's residual is not what the echo showed."""
        _, sig = self._aligned_uncalibrated(True, 0.0, n_hops=160)
        self.assertTrue(np.all(np.diff(sig[60:], axis=0) <= 1e-12))
        _, sig = self._aligned_uncalibrated(True, 0.0, n_hops=200, calibrated_after_s=6.0)
        self.assertLess(sig[100].max(), 0.05)          # 5 s: set from the phases
        self.assertGreater(sig[125].min(), 0.3)       # after 6 s: re-opened

    def test_fitted_bias_removed_is_not_the_phases(self):
        """When the tracker has removed a cos offset fitted from the Doppler from an
        uncalibrated array's bearings (links.Link.cos_offset_removed), what is left of the bias
        is that fit's error, which the echo's element phases do not tell: the bias keeps its
        prior (its sigma still above 0.1 deg after 10 s), not the phases' ~0."""
        _, sig = self._aligned_uncalibrated(True, 0.0, cos_offset_removed=0.02)
        self.assertGreater(sig[-1].min(), 0.1)


if __name__ == "__main__":
    gr_unittest.run(qa_fusion_bearings)
