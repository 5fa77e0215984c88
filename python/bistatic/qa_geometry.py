#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Geometry against hand-computed cases, so that a mistake shared by the simulator and the
trackers cannot hide."""

import numpy as np
from gnuradio import gr_unittest
from gnuradio.bistatic import geometry as g

LAM = 0.16


class qa_geometry(gr_unittest.TestCase):
    def test_target_on_baseline_has_no_doppler(self):
        # between tx and rx the two unit vectors cancel: any motion along the line is invisible
        row = g.doppler_row([30.0, 0.0], [100.0, 0.0], [0.0, 0.0], LAM)
        np.testing.assert_allclose(row, [0.0, 0.0], atol=1e-12)

    def test_target_moving_straight_at_receiver_behind_it(self):
        # tx, rx and target on the x axis, target beyond rx: both paths shrink by 1 m per m
        f = g.bistatic_doppler_hz([-50.0, 0.0], [1.0, 0.0], [100.0, 0.0], [0.0, 0.0], LAM)
        self.assertAlmostEqual(f, 2.0 / LAM, places=9)
        f = g.bistatic_doppler_hz([-50.0, 0.0], [-3.0, 0.0], [100.0, 0.0], [0.0, 0.0], LAM)
        self.assertAlmostEqual(f, -6.0 / LAM, places=9)

    def test_doppler_is_minus_range_rate_over_lambda(self):
        rng = np.random.default_rng(3)
        tx, rx = np.array([-140.0, 145.0]), np.array([0.0, 0.0])
        for _ in range(20):
            p, v = rng.uniform(-40, 40, 2) + [0, 30], rng.uniform(-5, 5, 2)
            dt = 1e-6
            rate = (g.bistatic_range_m(p + v * dt, tx, rx) - g.bistatic_range_m(p - v * dt, tx, rx)) / (2 * dt)
            self.assertAlmostEqual(g.bistatic_doppler_hz(p, v, tx, rx, LAM), -rate / LAM, places=5)

    def test_scalar_doppler_and_gradient_against_range_rate(self):
        # the EKF's scalar form: f = -d(range)/dt / lambda, and its position gradient by
        # central differences of that independent f, with the hand case of a target moving
        # straight at a receiver behind it
        f, row, _ = g.doppler_and_gradient(-50.0, 0.0, 1.0, 0.0, [100.0, 0.0], [0.0, 0.0], LAM)
        self.assertAlmostEqual(f, 2.0 / LAM, places=9)
        np.testing.assert_allclose(row, [2.0 / LAM, 0.0], atol=1e-9)
        self.assertIsNone(g.doppler_and_gradient(0.0, 0.0, 1.0, 0.0, [100.0, 0.0], [0.0, 0.0], LAM))
        rng = np.random.default_rng(5)
        tx, rx = np.array([-140.0, 145.0]), np.array([0.0, 0.0])

        def f_of(p, v, dt=1e-6):
            return -(g.bistatic_range_m(p + v * dt, tx, rx)
                     - g.bistatic_range_m(p - v * dt, tx, rx)) / (2 * dt) / LAM
        for _ in range(20):
            p, v = rng.uniform(-40, 40, 2) + [0, 30], rng.uniform(-5, 5, 2)
            f, _, grad = g.doppler_and_gradient(p[0], p[1], v[0], v[1], tx, rx, LAM)
            self.assertAlmostEqual(f, f_of(p, v), places=4)
            h = 1e-3
            for k in range(2):
                e = np.eye(2)[k] * h
                self.assertAlmostEqual(grad[k], (f_of(p + e, v) - f_of(p - e, v)) / (2 * h), places=3)

    def test_doppler_matrix_inverts_to_velocity(self):
        links = [([-140.0, 145.0], [0.0, 0.0], 0.162), ([200.0, 120.0], [40.0, 0.0], 0.160)]
        p, v = np.array([-12.0, 22.0]), np.array([2.0, -1.5])
        d = g.doppler_matrix(p, links)
        f = [g.bistatic_doppler_hz(p, v, *link) for link in links]
        np.testing.assert_allclose(np.linalg.solve(d, f), v, atol=1e-12)

    def test_coincident_target_is_refused(self):
        with self.assertRaises(ValueError):
            g.doppler_row([0.0, 0.0], [100.0, 0.0], [0.0, 0.0], LAM)

    def test_steering_vector(self):
        np.testing.assert_allclose(g.steering_vector(90.0, 4, 0.08, LAM), np.ones(4), atol=1e-12)
        # endfire: a full path difference of one spacing per element
        a = g.steering_vector(0.0, 3, 0.04, LAM)
        np.testing.assert_allclose(np.angle(a[1]), 2 * np.pi * 0.04 / LAM, atol=1e-12)
        self.assertAlmostEqual(g.angle_of_arrival_deg([0.0, 10.0], [0.0, 0.0], 30.0), 60.0)

    def test_wavelength(self):
        self.assertAlmostEqual(g.wavelength_m(1.85e9), 0.16205, places=5)
        with self.assertRaises(ValueError):
            g.wavelength_m(0.0)


if __name__ == "__main__":
    gr_unittest.run(qa_geometry)
