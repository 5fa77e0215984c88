#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Trackers on the simulator's preset flights (scene.preset_*: U-shape, triangle).

Receivers: the presets' rx1 (0, 0) with its eNB at (-140, 145) (201 m, 1.85 GHz), rx2 (40, 0)
with its eNB at (230, -100) (215 m, 1.87 GHz), here with 8-element half-wavelength ULAs on
axes 0 and 10 deg; the drone 20-62 m from the receivers at 3-3.5 m/s; hop 0.05 s, rx2's hops
13 ms after rx1's (time alignment is exercised everywhere). The detections are synthesized
from the tracker's own geometry (qa_fixtures.py): these are tests of the tracking logic.
"""

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
import time
import unittest

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest

from gnuradio.bistatic import detection, scene
from gnuradio.bistatic.track_sink import rows_from_pmt
from gnuradio.bistatic.qa_fixtures import (position_errors_m, preset_receivers, preset_trajectory,
                                           synthesize_detections)
from gnuradio.bistatic.tracking.blocks import tracker
from gnuradio.bistatic.tracking import steps
from gnuradio.bistatic.tracking.engine import Tracker
from gnuradio.bistatic.tracking.fusion import FusionEKF
from gnuradio.bistatic.tracking.links import make_links, velocity_from_doppler
from gnuradio.bistatic.tracking.methods import METHODS
from gnuradio.bistatic.tracking.records import AoaMeasurement, Detections, DopplerMeasurement

REC = preset_receivers(8, axes_deg=(0.0, 10.0))
TRAJ = {n: preset_trajectory(n) for n in scene.PRESETS}
OFFS = {"rx2": 0.013}
_cache = {}


def dets(name, noisy, seed=0, rec=None):
    key = (name, noisy, seed, id(rec))
    if key not in _cache:
        kw = dict(doppler_sigma_hz=0.2, p_false=0.05, p_miss=0.05, aoa_sigma_deg=1.5) if noisy else {}
        _cache[key] = synthesize_detections(rec or REC, TRAJ[name], time_offsets_s=OFFS,
                                              seed=seed, **kw)
    return _cache[key]


def path_rate_doppler_hz(r, p_before, p_after, dt_s):
    """The Doppler of receiver dict r from the bistatic path length's rate between two
    positions dt_s apart, -(d/dt)(|p - tx| + |p - rx|) / lambda (not the tracker's model)."""
    tx, rx = np.asarray(r["illuminator_m"], float), np.asarray(r["position_m"], float)
    path = [np.linalg.norm(q - tx) + np.linalg.norm(q - rx) for q in (p_before, p_after)]
    return -(path[1] - path[0]) / dt_s / (299792458.0 / r["carrier_hz"])


def errors(rows, name):
    return position_errors_m(rows, TRAJ[name])


def start(name):
    return TRAJ[name].position(0.0)


class qa_tracker(gr_unittest.TestCase):

    def test_noise_free_within_1cm(self):
        for name in TRAJ:
            for method in ("paper", "fusion"):
                rows = Tracker(REC, method, start(name)).run(dets(name, False))
                e = errors(rows, name)
                self.assertGreater(len(rows), 250)
                self.assertLess(e.max(), 0.01, (name, method, e.max()))

    @unittest.skipIf((os.cpu_count() or 1) < 2, "OpenBLAS runs one thread on one core anyway")
    def test_tracker_runs_blas_on_one_thread(self):
        # numpy already loaded without OPENBLAS_NUM_THREADS (a user's flowgraph, `python3 -m
        # gnuradio.bistatic.cli`): the tracker sets OpenBLAS to one thread (its 4x4 inverses
        # cost 30x with the workers), read back from the library numpy loaded
        code = textwrap.dedent("""
            import ctypes
            import numpy as np
            from gnuradio.bistatic.qa_fixtures import preset_receivers
            from gnuradio.bistatic.tracking.engine import Tracker
            libs = {l.split()[-1] for l in open("/proc/self/maps") if "openblas" in l.lower()}
            get = [getattr(ctypes.CDLL(p), "openblas_get_num_threads") for p in libs
                   if p.startswith("/")]
            before = get[0]()
            Tracker(preset_receivers(8), "fusion", (0.0, 40.0))
            print(before, get[0]())
        """)
        env = {k: v for k, v in os.environ.items()
               if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "GOTO_NUM_THREADS")}
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr[-2000:])
        before, after = map(int, p.stdout.split())
        self.assertGreater(before, 1)  # else the check below shows nothing
        self.assertEqual(after, 1)

    def test_hover_in_the_notch_held(self):
        """A 1-element pair, known start: 4 s at 3 m/s, a 4 s hover (zero Doppler at both
        receivers, inside the detector's 2 Hz notch: no detection at all), then on. The truth
        Doppler is the path length's rate, -(d/dt)(|p - tx| + |p - rx|) / lambda, by central
        differences of the flight (not the tracker's model). Fusion takes the misses as
        |f| < 2 Hz: the hover's error stays under 0.5 m; bridged on the slope into the notch
        (weight 0 beyond it) the EKF coasts on and is metres off."""
        rec = preset_receivers(1)
        traj = scene.WaypointTrajectory([(14.0, 30.0), (26.0, 30.0), (26.0, 40.0)], 3.0,
                                        turn_s=0.3, hold_s=[0.0, 4.0, 0.0])
        dets_, _ = self._path_rate_detections(rec, traj, 0.3, 10.8, 2.0)
        self.assertEqual(len(dets_), 2 * 210)
        p0 = traj.position(0.3)
        rows = Tracker(rec, "fusion", p0, initial_time_s=0.3, notch_hz=2.0).run(dets_)
        t = np.array([r.time_s for r in rows])
        e = position_errors_m(rows, traj)
        hover = (t > 4.6) & (t < 8.0)
        self.assertGreater(hover.sum(), 50)
        self.assertLess(e[hover].max(), 0.5, e[hover].max())

    @staticmethod
    def _path_rate_detections(rec, traj, t0, t1, notch_hz, hop=0.05):
        """Detections of every receiver from the path length's rate, -(d/dt)(|p - tx| +
        |p - rx|) / lambda by central differences of the flight (not the tracker's model),
        none where |f| < notch_hz; the truth Doppler per receiver too."""
        dets_, truth = [], {}
        for r in rec:
            fr = []
            for k in range(int((t1 - t0) / hop)):
                t = t0 + k * hop
                f = path_rate_doppler_hz(r, traj.position(t - 1e-3), traj.position(t + 1e-3), 2e-3)
                fr.append((t, f))
                fs = [f] if abs(f) >= notch_hz else []
                dets_.append(Detections(r["name"], t, k, True, (), np.array(fs), np.ones(len(fs)),
                                        np.full(len(fs), 0.1), np.full(len(fs), 30.0),
                                        np.zeros(len(fs), np.int32), fs[0] if fs else np.nan,
                                        1.0, np.ones((len(fs), 1), np.complex64)))
            truth[r["name"]] = np.array(fr)
        dets_.sort(key=lambda d: d.time_s)
        return dets_, truth

    def test_fast_notch_crossing_followed(self):
        """A 1-element pair, known start: a straight flight at 8 m/s (no manoeuvre) that passes
        2 m from rx1's antenna, across the line to its eNB. There rx1's path length changes
        its rate by v^2 / d = 32 m/s^2 (the receiver leg's curvature at the closest approach;
        the eNB leg is almost still), so its Doppler crosses the 2 Hz notch at v^2 / (d
        lambda) = 198 Hz/s (truth from the path length's rate, checked here): five times
        the gap filler's 40 Hz/s, whose gate loses the echo on the far side and whose value
        stays at the notch for a few hops. The detections beyond the notch are the echo:
        taken, the track stays within 5 cm (the filler's notch taken as an interval instead:
        2.3 m at the end)."""
        rec = preset_receivers(1)
        u, n = np.array([1.0, 1.0]) / math.sqrt(2), np.array([1.0, -1.0]) / math.sqrt(2)
        d0, v = 2.0, 8.0
        traj = scene.WaypointTrajectory([tuple(d0 * n - 18 * u), tuple(d0 * n + 18 * u)], v)
        dets_, truth = self._path_rate_detections(rec, traj, 0.3, 36.0 / v - 0.1, 2.0)
        f1 = truth["rx1"]
        k = int(np.argmin(np.abs(f1[:, 1])))
        rate = (f1[k + 1, 1] - f1[k - 1, 1]) / (f1[k + 1, 0] - f1[k - 1, 0])
        lam = 299792458.0 / rec[0]["carrier_hz"]
        self.assertAlmostEqual(abs(rate) / (v ** 2 / (d0 * lam)), 1.0, delta=0.1)
        rows = Tracker(rec, "fusion", traj.position(0.3), initial_time_s=0.3,
                       notch_hz=2.0).run(dets_)
        e = position_errors_m(rows, traj)
        self.assertLess(e.max(), 0.05, e.max())
        # no row says "in the notch" for rx1 while its echo is clearly out of it (the gap
        # filler's backward chain or the fusion's notch_contradicted takes those detections)
        t_rows = np.array([r.time_s for r in rows])
        f_true = np.interp(t_rows, f1[:, 0], f1[:, 1])
        bridged = [r.time_s for r, f in zip(rows, f_true)
                   if abs(f) > 4.0 and "rx1:notch" in r.flags]
        self.assertEqual(bridged, [])

    def test_reversal_crosses_zero_at_every_receiver(self):
        """A 1-element pair, known start: out and back along y = 30 m at 2 m/s, the reversal
        taking 4 s. The velocity passes through 0, so both receivers' Doppler (the path
        length's rate, checked here) cross zero at once, each on its own line, and both are in
        the 2 Hz notch together. Each receiver's miss then has its crossing line as mean (the
        notch's spread around it): the track stays within 0.02 m; around 0 Hz, 0.065 m."""
        rec = preset_receivers(1)
        traj = scene.WaypointTrajectory([(10.0, 30.0), (30.0, 30.0), (10.0, 30.0)], 2.0,
                                        turn_s=4.0)
        dets_, truth = self._path_rate_detections(rec, traj, 0.3, traj.duration_s - 0.1, 2.0)
        inside = [np.abs(truth[n][:, 1]) < 2.0 for n in ("rx1", "rx2")]
        both = truth["rx1"][inside[0] & inside[1], 0]
        self.assertGreater(len(both), 10)
        crossings = [truth[n][np.flatnonzero(np.diff(np.sign(truth[n][:, 1])) != 0)[0], 0]
                     for n in ("rx1", "rx2")]
        self.assertLess(abs(crossings[0] - crossings[1]), 0.1)
        rows = Tracker(rec, "fusion", traj.position(0.3), initial_time_s=0.3,
                       notch_hz=2.0).run(dets_)
        self.assertLess(position_errors_m(rows, traj).max(), 0.02)

    def test_long_stay_on_the_zero_doppler_ellipse(self):
        """A 1-element pair, known start: a 6 m leg, then 12 s at 2 m/s along rx1's bistatic
        ellipse (|p - tx| + |p - rx| constant: rx1's Doppler is 0 by construction, checked here
        from the path length's rate), so rx1's echo stays in the 2 Hz notch while rx2 sees it.
        Inside, a miss tells only |f| < 2 Hz; after a CAF window the echo is no longer near
        the edge it went in at, and each window's miss is one observation of mean 0 and
        variance c^2 / 3: taken so (once per window), the track stays within 0.1 m (as no news,
        the velocity component rx1 sees drifts inside the notch: 1.5 m)."""
        rec = preset_receivers(1)
        tx, rx = np.asarray(rec[0]["illuminator_m"], float), np.asarray(rec[0]["position_m"], float)
        p = np.array([20.0, 25.0])
        a = 0.5 * (np.linalg.norm(p - tx) + np.linalg.norm(p - rx))
        b = math.sqrt(a * a - 0.25 * np.linalg.norm(tx - rx) ** 2)
        u = (rx - tx) / np.linalg.norm(rx - tx)
        w = np.array([-u[1], u[0]])
        q = p - 0.5 * (tx + rx)
        th0 = math.atan2(q @ w / b, q @ u / a)
        ellipse = [tuple(0.5 * (tx + rx) + a * math.cos(th) * u + b * math.sin(th) * w)
                   for th in np.linspace(th0, th0 + 0.3, 60)]
        traj = scene.WaypointTrajectory([tuple(p - 6.0 / math.sqrt(2))] + ellipse, 2.0,
                                        turn_s=0.2)
        dets_, truth = self._path_rate_detections(rec, traj, 0.3, traj.duration_s - 0.1, 2.0)
        f1 = truth["rx1"]
        on = f1[(f1[:, 0] > 3.5) & (f1[:, 0] < traj.duration_s - 0.5)]
        self.assertGreater(on[-1, 0] - on[0, 0], 12.0)
        self.assertLess(np.abs(on[:, 1]).max(), 0.3)
        rows = Tracker(rec, "fusion", traj.position(0.3), initial_time_s=0.3,
                       notch_hz=2.0).run(dets_)
        e = position_errors_m(rows, traj)
        self.assertLess(e.max(), 0.1, e.max())

    def test_slow_notch_crossing_held_by_the_filler_line(self):
        """A 1-element pair, known start: 24 m at 2 m/s along the tangent of rx1's bistatic
        ellipse at (15, 35) (|p - tx| + |p - rx| stationary there, so rx1's Doppler, the path
        length's rate, crosses 0 Hz slowly: inside the 2 Hz notch for over 8 s, checked
        here), then two more legs. rx2 alone sees the motion meanwhile; the interval |f| <
        2 Hz is no news while the prediction is inside, and the white acceleration lets the
        velocity component rx1 measures wander (1 m/s after 10 s): the smoothed track is 0.62
        m off (one pass). Each CAF window's miss taken as one observation of the gap filler's
        crossing line (the notch's spread about it): within 0.1 m."""
        from unittest import mock
        from gnuradio.bistatic.tracking.methods import FusionMethod
        rec = preset_receivers(1)
        tx, rx = np.asarray(rec[0]["illuminator_m"], float), np.asarray(rec[0]["position_m"], float)
        p0 = np.array([15.0, 35.0])
        b = (p0 - tx) / np.linalg.norm(p0 - tx) + (p0 - rx) / np.linalg.norm(p0 - rx)
        d = np.array([-b[1], b[0]]) / np.linalg.norm(b)
        traj = scene.WaypointTrajectory([tuple(p0 - 12.0 * d), tuple(p0 + 12.0 * d),
                                         (25.0, 45.0), (5.0, 45.0)], 2.0, turn_s=0.5)
        dets_, truth = self._path_rate_detections(rec, traj, 0.3, traj.duration_s - 0.1, 2.0)
        f1 = truth["rx1"]
        # the first stay in the notch: one run of hops, entered and left on opposite sides
        first = np.flatnonzero(np.abs(f1[:, 1]) < 2.0)
        run = first[:np.argmax(np.diff(first) > 1)] if np.any(np.diff(first) > 1) else first
        self.assertGreater(f1[run[-1], 0] - f1[run[0], 0], 8.0)
        self.assertLess(f1[run[0], 1] * f1[run[-1], 1], 0.0)
        # one pass: the second's small process noise on a straight leg also holds it
        with mock.patch.object(FusionMethod, "TWO_PASS", False):
            rows = Tracker(rec, "fusion", traj.position(0.3), initial_time_s=0.3,
                           notch_hz=2.0).run(dets_)
        e = position_errors_m(rows, traj)
        self.assertLess(e.max(), 0.1, e.max())

    def test_receiver_joining_late_second_pass(self):
        """Three 1-element receivers (the presets' and rx3 at (-30, 10) with its eNB at (-250,
        -60), 1.83 GHz), known start at t = 0: a straight leg at 7 m/s, truth Doppler from
        the path length's rate; rx2's and rx3's first detections come at 0.5 s, rx1's at
        0.25 s. The first steps see the velocity along rx1's bisector only, the EKF starts
        at 0 m/s (D^-1 f undefined) and its linearisation there pulls the smoothed track 5 cm
        (one start sigma) off. The second offline pass starts from the first pass's smoothed
        velocity, with the small process noise of a leg the first pass found straight: 2 mm."""
        from unittest import mock
        from gnuradio.bistatic.tracking.methods import FusionMethod
        rec = preset_receivers(1)
        rec.append(dict(rec[1], name="rx3", position_m=[-30.0, 10.0],
                        illuminator_m=[-250.0, -60.0], carrier_hz=1.83e9))
        traj = scene.WaypointTrajectory([(5.0, 30.0), (35.0, 40.0), (10.0, 55.0)], 7.0,
                                        turn_s=0.5)
        dets_, _ = self._path_rate_detections(rec, traj, 0.25, traj.duration_s - 0.1, 2.0)
        dets_ = [d for d in dets_ if d.receiver == "rx1" or d.time_s >= 0.5]

        def worst(two_pass):
            with mock.patch.object(FusionMethod, "TWO_PASS", two_pass):
                rows = Tracker(rec, "fusion", traj.position(0.0), initial_time_s=0.0,
                               notch_hz=2.0, initial_position_sigma_m=0.05).run(dets_)
            return position_errors_m(rows, traj).max()
        self.assertLess(worst(True), 0.01)
        self.assertGreater(worst(False), 0.03)

    def test_notch_stay_on_one_side_is_not_zero(self):
        """The demo's U-shape flight, 1-element pair, known start: rx1's echo comes to the 2 Hz
        notch from below at about 23.6 s, stays between -2 and 0 Hz (touching 0 at ~24.7 s,
        at most 0.07 Hz above) and leaves below at about 27.4 s (truth from the path length's
        rate, checked here). What the misses say is -2 < f < 0: taken as 0 Hz with the notch's
        spread at every hop (main before this test) the track is 0.31 m off after the stay;
        as the interval 0.19 m (without an array only rx2's Doppler sees the motion then)."""
        rec = preset_receivers(1)
        traj = TRAJ["u-shape"]
        dets_, truth = self._path_rate_detections(rec, traj, 0.3, 30.0, 2.0)
        f1 = truth["rx1"]
        inside = f1[np.abs(f1[:, 1]) < 2.0]
        stay = inside[inside[:, 0] > 20.0]
        # the geometry this test is about: one stay of > 3 s below 0 Hz (at most 0.1 Hz above)
        self.assertGreater(stay[-1, 0] - stay[0, 0], 3.0)
        self.assertLess(stay[:, 1].max(), 0.1)
        rows = Tracker(rec, "fusion", traj.position(0.3), initial_time_s=0.3,
                       notch_hz=2.0).run(dets_)
        t = np.array([r.time_s for r in rows])
        e = position_errors_m(rows, traj)
        after = (t > stay[0, 0]) & (t < 29.5)
        self.assertGreater(after.sum(), 100)
        self.assertLess(e[after].max(), 0.25, e[after].max())

    def test_ghost_start_rewritten_when_the_echo_emerges(self):
        """A 1-element pair, known start at (10, 35): the first leg (1.8 s at 2 m/s) runs
        along rx2's iso-Doppler line (perpendicular to its bistatic bisector u_tx + u_rx), so
        rx2's echo is inside the 2 Hz notch (undetected) for its first ~1.4 s, then the drone
        turns along the bisector and rx2's Doppler falls to -25 Hz. An LTE ghost line sits at
        a constant -165 Hz, 25 dB below the echo (|R| 0.056 against 1), in every rx2 hop, so
        rx2's gap filler can only start on the ghost. Truth Doppler: the path length's rate
        (_path_rate_detections). Offline, the segment started on the ghost is rewritten as
        the notch's once the echo emerges 25 dB stronger at the notch edge: the track stays
        within 0.5 m (0.35 m: for 1.4 s only the notch's interval tells rx2's Doppler); taken
        as a Doppler, -165 Hz for 1.4 s is a 13 m/s velocity along the bisector and the track
        is 25.6 m off at p90 without the rewrite."""
        rec = preset_receivers(1)
        r2 = rec[1]
        tx2, rx2 = np.asarray(r2["illuminator_m"], float), np.asarray(r2["position_m"], float)
        p0 = np.array([10.0, 35.0])
        b = (p0 - tx2) / np.linalg.norm(p0 - tx2) + (p0 - rx2) / np.linalg.norm(p0 - rx2)
        b /= np.linalg.norm(b)
        p1 = p0 + 3.6 * np.array([-b[1], b[0]])
        traj = scene.WaypointTrajectory([tuple(p0), tuple(p1), tuple(p1 + 14.0 * b)], 2.0,
                                        turn_s=0.3)
        dets_, truth = self._path_rate_detections(rec, traj, 0.0, 8.0, 2.0)
        f2 = truth["rx2"]
        first_out = f2[np.abs(f2[:, 1]) >= 2.0][0, 0]
        # the geometry this test is about: rx2 in the notch for over a second at the start,
        # rx1 out of it
        self.assertGreater(first_out, 1.0)
        self.assertGreater(np.abs(truth["rx1"][:, 1]).min(), 3.0)
        ghost = -165.0
        with_ghost = []
        for d in dets_:
            if d.receiver == "rx2":
                f = np.append(d.doppler_hz, ghost)
                n = len(f)
                d = Detections("rx2", d.time_s, d.hop_index, True, (), f,
                               np.append(d.magnitude, 0.056), np.full(n, 0.1), np.full(n, 30.0),
                               np.zeros(n, np.int32), float(f[0]), 1.0,
                               np.ones((n, 1), np.complex64))
            with_ghost.append(d)
        rows = Tracker(rec, "fusion", p0, initial_time_s=0.0, notch_hz=2.0).run(with_ghost)
        e = position_errors_m(rows, traj)
        self.assertLess(np.percentile(e, 90), 0.5, np.percentile(e, 90))
        early = [r for r in rows if r.time_s < first_out - 0.3]
        self.assertTrue(early and all("rx2:notch" in r.flags for r in early))

    def test_biased_bearing_keeps_its_doppler(self):
        """A 4-element array whose bearings are biased 15 deg (element phase errors), the
        echo's Doppler 0.3 Hz off the prediction (1.3 sigma of the 0.5 Hz Doppler noise):
        the joint (Doppler, bearing) gate rejects the detection, but the Doppler of the echo
        the gap filler follows still updates the state (flag aoa_inconsistent); main dropped
        it (unassociated) and rx2 of M4-phase-errors-00 went without Doppler for 223 hops.
        A unit test of the association logic (prediction from the EKF's own model)."""
        from gnuradio.bistatic import geometry
        from gnuradio.bistatic.tracking.records import DetectionSet
        links = make_links(preset_receivers(4))
        ekf = FusionEKF(links, [1, 1], doppler_sigma_hz=0.5, aoa_sigma_deg=2.0)
        p, v = np.array([10.0, 40.0]), np.array([2.0, -1.0])
        ekf.start(0.0, p, 0.05, v, 0.5)
        l = links[1]
        f0 = geometry.doppler_and_gradient(p[0], p[1], v[0], v[1], l.tx, l.doppler_rx,
                                           l.wavelength)[0]
        dx, dy = p - l.rx
        theta = abs(math.degrees(math.atan2(dy, dx)) - l.axis_deg)   # true angle from the axis
        bad = theta + 15.0
        f_meas = f0 + 0.3
        flags = ekf.step(0.0, [DetectionSet(1, np.array([f_meas]), np.array([bad]), 0.0,
                                            f_meas, bad)])
        self.assertIn(f"{l.name}:aoa_inconsistent", flags)
        x = ekf.x
        f1 = geometry.doppler_and_gradient(x[0], x[1], x[2], x[3], l.tx, l.doppler_rx,
                                           l.wavelength)[0]
        self.assertLess(abs(f1 - f_meas), 0.5 * abs(f0 - f_meas))

    def test_biased_bearings_do_not_move_a_known_start(self):
        """Two 4-element arrays whose bearings share a bias of 0.5 deg (a calibration
        residual: the campaign's calibrated arrays measure 0.1-0.5 deg, with 0.02-0.1 deg of
        scatter about it), a straight flight 40-60 m from them at 3 m/s, 10 s, a known start
        (0.05 m). Doppler from the path length's rate, bearings from the drone's position by
        hand (atan2 from each array, not the tracker's model). 200 bearings per array of the
        same bias say nothing a single one does not: the bias is a state of its own, and the
        smoothed track stays within 0.1 m of the flight (0.06); with bearings taken as
        independent noise it is pulled about range x bias (0.39 m)."""
        rec = preset_receivers(4)
        links = make_links(rec)
        p0, v = np.array([10.0, 45.0]), np.array([3.0, -1.0])
        rng = np.random.default_rng(3)

        def run(bias_sigma_deg):
            ekf = FusionEKF(links, [1, 1], accel_mps2=3.0, doppler_sigma_hz=0.05,
                            aoa_sigma_deg=1.0, aoa_bias_sigma_deg=bias_sigma_deg,
                            aoa_bias_walk_deg=0.05)
            ekf.start(0.0, p0, 0.05, v, 6.0)
            truth = []
            for k in range(1, 201):
                t = 0.05 * k
                p = p0 + v * t
                meas = []
                for i, (r, l) in enumerate(zip(rec, links)):
                    meas.append(DopplerMeasurement(
                        i, path_rate_doppler_hz(r, p - v * 1e-3, p + v * 1e-3, 2e-3) +
                        rng.normal(0, 0.02)))
                    d = p - l.rx
                    theta = abs(math.degrees(math.atan2(d[1], d[0])) - l.axis_deg)
                    meas.append(AoaMeasurement(i, theta + 0.5 + rng.normal(0, 0.05)))
                self.assertEqual(ekf.step(t, meas), [])
                truth.append(p)
            return np.linalg.norm(FusionEKF.rts(ekf.hist)[:, :2] - np.array(truth), axis=1)

        e = run(1.0)
        self.assertLess(e.max(), 0.1, e.max())
        self.assertGreater(run(0.0).max(), 0.2)   # the independent-noise model is pulled

    def test_echo_contradicting_the_calibration_is_uncalibrated(self):
        """Two 4-element arrays whose detections say calibrated (array_calibrated True), the
        u-shape flight (noise-free snapshots from the tracker's own model). rx2's snapshots
        carry element phases (0, -6.3, -2.1, -0.6) deg that no plane wave fits (3.4 deg rms
        after the line: what clutter near the direct path left in the independent M4
        recording's calibration): the echo contradicts the calibration, and rx2 counts as
        uncalibrated (its bearings get the phase monitor's sigma); rx1, and rx2 with an
        aligned array, stay calibrated."""
        rec = preset_receivers(4)
        base = synthesize_detections(rec, TRAJ["u-shape"], seed=2)
        bad = np.exp(1j * np.radians([0.0, -6.3, -2.1, -0.6]))

        def run(pattern):
            d = [dataclasses.replace(x, array_calibrated=True,
                                     snapshots=(x.snapshots * pattern).astype(np.complex64)
                                     if x.receiver == "rx2" and x.count else x.snapshots)
                 for x in base]
            trk = Tracker(rec, "fusion", start("u-shape"))
            trk.run(d)
            return [trk._calibrated_at(i, 5.0) for i in range(2)]

        self.assertEqual(run(bad), [True, False])
        self.assertEqual(run(np.ones(4)), [True, True])

    def test_manoeuvre_widens_the_prediction_not_rejected(self):
        """The EKF after a straight leg east at 5 m/s (its velocity known to 0.05 m/s) while
        the drone has turned north at the same speed: the Doppler of the turned flight (the
        path length's rate by central differences, not the tracker's model) is 8-10 sigma of
        the prediction's spread off at rx2. Taken as a manoeuvre (the step's process noise
        scaled until the spread explains it), the track is within 0.25 m after 0.5 s;
        rejected as an outlier for two steps, 0.44 m."""
        rec = preset_receivers(1)
        links = make_links(rec)

        def doppler(r, p, v):
            return path_rate_doppler_hz(r, p - v * 1e-3, p + v * 1e-3, 2e-3)

        p0, v_old, v_new = np.array([20.0, 30.0]), np.array([5.0, 0.0]), np.array([0.0, 5.0])
        ekf = FusionEKF(links, [1, 1], accel_mps2=3.0, doppler_sigma_hz=0.5)
        ekf.start(0.0, p0, 0.05, v_old, 0.05)
        flags = []
        for k in range(1, 11):
            t = 0.05 * k
            flags += ekf.step(t, [DopplerMeasurement(i, doppler(r, p0 + v_new * t, v_new))
                                  for i, r in enumerate(rec)])
        self.assertEqual(flags, [])
        self.assertLess(np.linalg.norm(ekf.x[:2] - (p0 + v_new * 0.5)), 0.25)
        self.assertLess(np.linalg.norm(ekf.x[2:] - v_new), 0.1)

    def test_truncated_normal_moments(self):
        """The interval update's moments against closed forms and scipy's truncnorm (an
        independent implementation), including far tails where Phi(b) - Phi(a) underflows
        a naive difference."""
        from scipy.stats import truncnorm
        from gnuradio.bistatic.tracking.fusion import truncated_normal_moments
        m, v = truncated_normal_moments(0.0, np.inf)          # half-normal
        self.assertAlmostEqual(m, np.sqrt(2 / np.pi), places=12)
        self.assertAlmostEqual(v, 1 - 2 / np.pi, places=12)
        for a, b in ((-1.0, 1.0), (-np.inf, -2.0), (0.3, 0.9), (5.0, 7.0), (-9.0, -8.5),
                     (-0.5, np.inf), (4.0, np.inf)):
            m, v = truncated_normal_moments(a, b)
            mr, vr = truncnorm.stats(a, b, moments="mv")
            self.assertAlmostEqual(m, float(mr), places=7, msg=(a, b))
            self.assertAlmostEqual(v, float(vr), places=6, msg=(a, b))

    def test_interval_update_no_news_inside_pulled_outside(self):
        """|f| < 2 Hz at one receiver: a prediction inside is left as it is (every f there
        explains the miss); one at +5 Hz is moved into the interval's reach and its Doppler
        variance shrinks."""
        from gnuradio.bistatic import geometry
        from gnuradio.bistatic.tracking.records import DopplerMeasurement
        links = make_links(preset_receivers(1))
        ekf = FusionEKF(links, [1, 1], doppler_sigma_hz=0.5, notch_hz=2.0, window_s=0.5)

        def doppler(x):
            l = links[0]
            return geometry.doppler_and_gradient(x[0], x[1], x[2], x[3], l.tx, l.doppler_rx,
                                                 l.wavelength)
        # a velocity whose rx1 Doppler is ~ +0.5 Hz, then one at ~ +5 Hz
        p = np.array([10.0, 40.0])
        row = np.array(doppler([p[0], p[1], 1.0, 0.0])[1])
        for target_hz, inside in ((0.5, True), (5.0, False)):
            v = row / row.dot(row) * target_hz
            ekf.start(0.0, p, 0.05, v, 0.5)
            x0, P0 = ekf.x.copy(), ekf.P.copy()
            f0 = doppler(x0)[0]
            self.assertAlmostEqual(f0, target_hz, places=6)
            ekf.step(0.0, [DopplerMeasurement(0, np.nan, 0.0, 0.0, (-2.0, 2.0))])
            f1, _, _ = doppler(ekf.x)
            if inside:
                np.testing.assert_array_equal(ekf.x, x0)
            else:
                self.assertLess(f1, 2.0 + 2 * 0.5)
                self.assertLess(f1, f0 - 2.0)
                H = np.array(doppler(x0)[1] + (0.0, 0.0))
                self.assertLess(H[:2] @ ekf.P[2:, 2:] @ H[:2], H[:2] @ P0[2:, 2:] @ H[:2])

    def test_noisy_known_start_and_baseline_fails(self):
        for name in TRAJ:
            d = dets(name, True, seed=1)
            paper = errors(Tracker(REC, "paper", start(name)).run(d), name)
            base = errors(Tracker(REC, "baseline", start(name)).run(d), name)
            fusion = errors(Tracker(REC, "fusion", start(name)).run(d), name)
            self.assertLess(np.percentile(paper, 90), 0.3, name)
            self.assertLess(np.percentile(fusion, 90), 0.3, name)
            self.assertGreater(np.percentile(base, 90), 1.0, name)        # visibly fails
            self.assertGreater(np.percentile(base, 90), 5 * np.percentile(paper, 90), name)

    def test_noisy_start_from_aoa(self):
        for name in TRAJ:
            d = dets(name, True, seed=2)
            tr = Tracker(REC, "fusion", None)
            rows = tr.run(d)
            e = errors(rows, name)
            self.assertLess(np.percentile(e, 90), 0.7, name)
            self.assertIn("start_from_aoa", rows[0].flags)
            self.assertEqual(tr.sides, [1, 1])
            a = errors(Tracker(REC, "aoa", None).run(d), name)
            self.assertGreater(np.percentile(a, 90), np.percentile(e, 90), name)
            self.assertLess(np.percentile(a, 90), 4.0, name)

    def test_fusion_converges_from_start_2m_off(self):
        """Start 2 m off (its sigma given as 2 m): fusion's final error < 0.3 m (and p90 < 0.3 m over the
        second half); the paper's integration keeps about the offset (> 1 m)."""
        for name in TRAJ:
            d = dets(name, True, seed=3)
            off = start(name) + np.array([1.2, -1.6])          # 2.0 m
            # the scenario says how well it knows the start: here to 2 m
            rows = Tracker(REC, "fusion", off, initial_position_sigma_m=2.0).run(d)
            e = errors(rows, name)
            self.assertLess(e[-1], 0.3, name)
            self.assertLess(np.percentile(e[len(e) // 2:], 90), 0.3, name)
            p = errors(Tracker(REC, "paper", off).run(d), name)
            self.assertGreater(p[-1], 1.0, name)

    def test_mirror_resolved_on_both_trajectories(self):
        """The 4 pairings of array sides: the Doppler picks the true one, also when
        the mirrored pairing is a perfectly consistent triangulation (both axes
        along the baseline: the mirror image of the track below the x axis), and
        when the true side is the 'minus' side (rx1's axis turned by 180 deg)."""
        for axes, want in (((0.0, 10.0), [1, 1]), ((0.0, 0.0), [1, 1]), ((180.0, 0.0), [-1, 1])):
            rec = preset_receivers(8, axes_deg=axes)
            for name in TRAJ:
                tr = Tracker(rec, "fusion", None)
                rows = tr.run(dets(name, True, seed=4, rec=rec))
                self.assertEqual(tr.sides, want, (axes, name, tr.mirror_scores))
                # the true pairing wins clearly: by 1.49x at the closest (axes 0/0, triangle)
                scores = sorted(tr.mirror_scores.values())
                self.assertLess(scores[0] * 1.3, scores[1], (axes, name, tr.mirror_scores))
                self.assertLess(np.percentile(errors(rows, name), 90), 0.7)

    def test_triangulation_track_exact_angles(self):
        """AoA-only track with noise-free detections: only the snapshot noise
        (30 dB) is left: under 0.2 m at the flights' 20-62 m ranges (0.175 m measured)."""
        for name in TRAJ:
            e = errors(Tracker(REC, "aoa", None).run(dets(name, False)), name)
            self.assertLess(np.percentile(e, 90), 0.2, name)

    def test_online_bounded_latency(self):
        name = "triangle"
        d = sorted(dets(name, True, seed=5), key=lambda x: x.time_s)
        tr = Tracker(REC, "fusion", start(name), offline=False, latency_hops=10, lag_hops=20)
        rows, lat = [], []
        for x in d:
            r = tr.push(x)
            rows += r
            lat += [x.time_s - q.time_s for q in r if q.time_s > 3.5]
        rows += tr.finish()
        t = np.array([r.time_s for r in rows])
        self.assertTrue(np.all(np.diff(t) > 0))
        self.assertLess(max(lat), (10 + 20 + 2) * 0.05)
        self.assertLess(np.percentile(errors(rows, name), 90), 0.3)

    def test_offline_steps_taken_while_streaming(self):
        # offline, rows wait for the end, but the grid steps run as the hops arrive (at the
        # end they were a serial tail of every `track`); paper's smoothing needs all hops first
        name = "u-shape"
        d = sorted(dets(name, True, seed=1), key=lambda x: x.time_s)
        for method in METHODS:
            tr = Tracker(REC, method, start(name))
            self.assertEqual([r for x in d[:len(d) // 2] for r in tr.push(x)], [])
            steps_at_half = tr._next_grid
            rows = [r for x in d[len(d) // 2:] for r in tr.push(x)] + tr.finish()
            self.assertGreater(len(rows), 250)
            if method == "paper":
                self.assertEqual(steps_at_half, 0)
            else:
                self.assertGreater(steps_at_half, 0.4 * len(rows), method)

    def test_near_singular_D_flagged_not_blown_up(self):
        # rows of D parallel: both links see the target straight "up"
        links = make_links([
            {"name": "a", "position_m": [0, 0], "illuminator_m": [0, -200], "carrier_hz": 1.85e9},
            {"name": "b", "position_m": [5, 0], "illuminator_m": [5, -200], "carrier_hz": 1.85e9}])
        v, cond, fl = velocity_from_doppler([2.5, 1000.0], [10.0, 10.5], links, [0.0, -0.8])
        self.assertIn("singular_D", fl)
        self.assertGreater(cond, 25)
        self.assertTrue(np.all(np.isfinite(v)))
        self.assertLess(np.linalg.norm(v), 5.0)
        # through the tracker: a low threshold flags rows, the track stays finite and close
        name = "u-shape"
        rows = Tracker(REC, "paper", start(name), max_cond=2.0).run(dets(name, True, seed=6))
        self.assertTrue(any("singular_D" in r.flags for r in rows))
        vals = np.array([[r.x_m, r.y_m, r.vx_mps, r.vy_mps] for r in rows])
        self.assertTrue(np.all(np.isfinite(vals)))
        self.assertLess(np.max(errors(rows, name)), 3.0)

    def test_bad_geometry_refused(self):
        good = REC
        cases = {
            "same place": [good[0], dict(good[1], position_m=[0.0, 0.0])],
            "illuminator at the receiver": [good[0], dict(good[1], illuminator_m=[40.0, 0.0])],
            "collinear": [dict(good[0], illuminator_m=[-200.0, 0.0]),
                          dict(good[1], illuminator_m=[250.0, 0.0])],
            "one receiver": [good[0]],
            "bad carrier": [good[0], dict(good[1], carrier_hz=0.0)],
            "duplicate names": [good[0], dict(good[1], name="rx1")],
        }
        for what, rec in cases.items():
            with self.assertRaises(ValueError, msg=what):
                Tracker(rec, "paper", [10.0, 20.0])
        with self.assertRaises(ValueError):
            Tracker(good, "kalman", [10.0, 20.0])
        with self.assertRaises(ValueError):      # no arrays and no start: no AoA fix
            Tracker(preset_receivers(1), "paper", None)

    def test_bad_input_flagged_never_nan(self):
        name = "u-shape"
        d = list(dets(name, True, seed=7))
        extra = []
        for x in d[:40]:
            extra.append(Detections("rx9", x.time_s, 0, True, (), np.array([1.0]),
                                              np.array([1.0]), np.ones(1), np.ones(1),
                                              np.zeros(1, np.int32), 1.0, 1.0,
                                              np.ones((1, 8), np.complex64)))
        back = Detections("rx1", 1.0, 999, True, (), np.array([50.0]), np.array([1.0]),
                                    np.ones(1), np.ones(1), np.zeros(1, np.int32), 50.0, 1.0,
                                    np.ones((1, 8), np.complex64))
        nanhop = Detections("rx2", 0, 0, True, (), np.array([np.nan]), np.array([1.0]),
                                      np.ones(1), np.ones(1), np.zeros(1, np.int32), np.nan, 1.0,
                                      np.full((1, 8), np.nan, np.complex64))
        rx1 = [x for x in d if x.receiver == "rx1"]
        rx2 = [x for x in d if x.receiver == "rx2"]
        nanhop.time_s = rx2[100].time_s + 0.001
        seq = rx1[:100] + [back] + rx1[100:] + rx2[:101] + [nanhop] + rx2[101:] + extra
        for method in METHODS:
            tr = Tracker(REC, method, start(name))
            rows = tr.run(seq)
            vals = np.array([[r.x_m, r.y_m, r.vx_mps, r.vy_mps] + list(r.doppler_hz.values())
                             for r in rows])
            self.assertTrue(np.all(np.isfinite(vals)), method)
            self.assertEqual(tr.unknown, {"rx9": 40})
            self.assertGreaterEqual(tr.num_backwards, 1, method)
            if method != "baseline":
                self.assertTrue(any("rx1:after_time_backwards" in r.flags for r in rows), method)
            bound = {"aoa": 3.0, "baseline": 10.0}.get(method, 0.5)
            self.assertLess(np.percentile(errors(rows, name), 90), bound, method)

    def test_receiver_starting_late_leaves_the_known_start_known(self):
        """rx2's stream starts 1 s after rx1's (its first 20 hops missing, hop indices from
        its own first sample): fusion's grid starts at rx1's first hop, rx2 joining when its
        first hop comes, so the known start is followed from its own time by rx1's Doppler
        and bearings. Starting the grid at rx2's first hop instead leaves the EKF 1.25 s of
        white acceleration between the start and its first measurement, which the bearings'
        bias state cannot take back."""
        name = "u-shape"
        late = [dataclasses.replace(d, time_s=d.time_s, hop_index=d.hop_index - 20)
                if d.receiver == "rx2" else d
                for d in dets(name, False) if d.receiver != "rx2" or d.time_s >= 1.0]
        rows = Tracker(REC, "fusion", start(name)).run(late)
        e = errors(rows, name)
        self.assertLess(rows[0].time_s, 0.3)     # rx1's first hop, not rx2's (1.25 s)
        self.assertIn("rx2:before_start", rows[0].flags)
        self.assertLess(e.max(), 0.05, e.max())

    def test_block_through_message_ports(self):
        name = "triangle"
        d = dets(name, True, seed=8)
        whole = Tracker(REC, "fusion", None, 0.05).run(d)
        tb = gr.top_block()
        blk = tracker(REC, "fusion", None, 0.05, True, batch_rows=100)
        dbg = blocks.message_debug()
        tb.msg_connect((blk, "track"), (dbg, "store"))
        tb.start()
        port = pmt.intern("detections")
        for x in sorted(d, key=lambda x: x.time_s):
            blk._post(port, detection.to_pmt(x))
        blk._post(port, pmt.intern("not a dict"))
        deadline = time.time() + 60
        while not blk.engine.finished and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
        tb.stop()
        tb.wait()
        # offline: the track at the end, in batches of at most 100 rows, in time order
        batches = [rows_from_pmt(dbg.get_message(i)) for i in range(dbg.num_messages())]
        self.assertEqual([len(b) for b in batches[:-1]], [100] * (len(batches) - 1))
        self.assertLessEqual(len(batches[-1]), 100)
        rows = [r for b in batches for r in b]
        self.assertGreater(len(rows), 250)
        self.assertEqual(len(batches), -(-len(rows) // 100))
        self.assertTrue(np.all(np.diff([r.time_s for r in rows]) > 0))
        self.assertEqual(set(rows[0].doppler_hz), {"rx1", "rx2"})
        self.assertLess(np.percentile(errors(rows, name), 90), 0.7)
        self.assertEqual(blk.num_bad, 1)
        # the same rows as the whole track in one piece (PMT keeps doubles exactly)
        self.assertEqual([row_key(r) for r in rows], [row_key(r) for r in whole])

    def test_rows_independent_of_arrival_order(self):
        # the receivers' detections reach the tracker interleaved as the scheduler runs the
        # detectors: by receiver, by time, reversed, or at random (each receiver's own in
        # order); the track must be the same row for row
        name = "u-shape"
        d = [x for x in dets(name, True, seed=3) if x.time_s < 12.0]   # past the AoA start
        per = {n: [x for x in d if x.receiver == n] for n in ("rx1", "rx2")}
        rng = np.random.default_rng(11)
        queues = {n: list(v) for n, v in per.items()}
        shuffled = []
        while any(queues.values()):
            n = rng.choice([k for k in queues if queues[k]])
            shuffled.append(queues[n].pop(0))
        orders = {"by receiver": per["rx1"] + per["rx2"], "reversed": per["rx2"] + per["rx1"],
                  "random": shuffled}
        p0 = start(name)
        cases = [("fusion", True, p0), ("fusion", True, None), ("fusion", False, p0),
                 ("paper", True, p0), ("paper", False, p0), ("baseline", True, p0),
                 ("aoa", False, None)]
        for method, offline, p in cases:
            tracks = {k: [row_key(r) for r in Tracker(REC, method, p, offline=offline).run(o)]
                      for k, o in orders.items()}
            ref = tracks.pop("by receiver")
            self.assertGreater(len(ref), 150, (method, offline))
            for k, rows in tracks.items():
                self.assertEqual(rows, ref, (method, offline, p is None, k))

    def test_rts_in_spilled_chunks(self):
        # the offline RTS pass over a record read back from its temporary file in chunks of
        # 7 steps, against the textbook RTS on the whole record in memory (written here)
        rng = np.random.default_rng(2)
        n = 61
        hist = []
        for k in range(n):
            F = np.eye(4) + np.diag(rng.uniform(0, 0.1, 2), 2)
            A = rng.normal(size=(4, 4))
            Pp = A @ A.T + np.eye(4)
            B = rng.normal(size=(4, 4))
            Pf = 0.5 * (B @ B.T) + 0.1 * np.eye(4)
            hist.append(np.concatenate(([0.05 * k], rng.normal(size=4), Pp.ravel(),
                                        rng.normal(size=4), Pf.ravel(), F.ravel())))
        H = np.array(hist)
        xs, Ps = H[:, 21:25].copy(), [H[k, 25:41].reshape(4, 4).copy() for k in range(n)]
        for k in range(n - 2, -1, -1):
            F, xp, Pp = H[k + 1, 41:57].reshape(4, 4), H[k + 1, 1:5], H[k + 1, 5:21].reshape(4, 4)
            C = Ps[k] @ F.T @ np.linalg.inv(Pp)
            xs[k] = xs[k] + C @ (xs[k + 1] - xp)
            Ps[k] = Ps[k] + C @ (Ps[k + 1] - Pp) @ C.T
        rec = steps.SmoothedSteps(chunk_rows=7)
        for k, h in enumerate(hist):
            rec.hist.append(h)
            rec.append(h[0], [float(k), -float(k)], ["rx1:gated"] if k % 5 == 0 else [])
        self.assertIsNotNone(rec.hist._file)    # spilled: 8 full chunks on disk
        out = list(rec.rows(FusionEKF.rts_backward))
        self.assertEqual(len(out), n)
        np.testing.assert_allclose(np.array([o[3] for o in out]), xs, rtol=0, atol=1e-12)
        self.assertEqual([o[0] for o in out], list(H[:, 0]))
        self.assertEqual([list(o[1]) for o in out], [[float(k), -float(k)] for k in range(n)])
        self.assertEqual([o[2] for o in out], [["rx1:gated"] if k % 5 == 0 else []
                                               for k in range(n)])
        np.testing.assert_allclose(FusionEKF.rts(hist), xs, rtol=0, atol=1e-12)

    def test_offline_fusion_same_whatever_the_chunk(self):
        # the record spilled every 13 steps gives the track of the record held whole
        d = dets("u-shape", True, seed=4)
        saved = steps.CHUNK_ROWS
        try:
            steps.CHUNK_ROWS = 10 ** 6
            whole = [row_key(r) for r in Tracker(REC, "fusion", start("u-shape")).run(d)]
            steps.CHUNK_ROWS = 13
            spilled = [row_key(r) for r in Tracker(REC, "fusion", start("u-shape")).run(d)]
        finally:
            steps.CHUNK_ROWS = saved
        self.assertGreater(len(whole), 250)
        self.assertEqual(spilled, whole)


def row_key(r):
    return (r.time_s, r.x_m, r.y_m, r.vx_mps, r.vy_mps, sorted(r.doppler_hz.items()),
            tuple(r.flags), r.abs_time_s)


if __name__ == "__main__":
    gr_unittest.run(qa_tracker)
