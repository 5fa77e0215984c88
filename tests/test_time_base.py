#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Time 0 and absolute time (issue 11, items 2 and 3), against the simulation's truth.

- Device time: the reference streams carry rx_time in GPS seconds (what a USRP gives with
  time_source=gpsdo), added with standard blocks (tags_strobe, skiphead, add) in a flowgraph a
  user builds; the known start is at time 0 = the first sample, so the track must match the
  truth.
- SigMF time: the second recording starts 0.5 s after the first (its first 0.5 s cut off);
  with core:datetime saying so the receivers are aligned and the track matches the truth;
  without (both "start together", the old behaviour) it is measurably worse.
"""

import dataclasses
import importlib
import json
import os
import shutil
import unittest

import numpy as np
import pmt
from gnuradio import blocks, gr

from gnuradio import bistatic
from gnuradio.bistatic import evaluate, sigmf_io
from gnuradio.bistatic.testing import SimulatedScene, cli

GPS_S = 1418000000   # GPS seconds in Dec 2024
DATETIME = "2026-05-01T12:00:00.000000000Z"
LATER = "2026-05-01T12:00:00.500000000Z"


class test_time_base(SimulatedScene):
    PREFIX = "bistatic_time_"
    SCENES = {"sim": ["--preset", "u-shape", "--duration", "6", "--elements", "2"]}

    def p90(self, track_csv):
        return evaluate.evaluate(track_csv, self.truth)["p90_m"]

    def test_gps_rx_time_known_start(self):
        # the user's graph: SigMF source (no tags of ours) -> rx_time GPS tag on the reference
        # (tags_strobe of zeros added to it) -> canceller -> detector -> tracker -> track sink
        scn = bistatic.read_scenario(self.scenario)
        fs = scn.sample_rate_hz
        tb = gr.top_block()
        config = bistatic.resolve_config(self.scenario)
        trk = bistatic.tracker(config, "fusion", "scenario")
        out = os.path.join(self.tmp, "gps.csv")
        snk = bistatic.track_sink(out, config)
        tb.msg_connect(trk, "track", snk, "track")
        for i, rx in enumerate(scn.receivers):
            m = rx["num_elements"]
            det = bistatic.caf_detector(fs, m, receiver=rx["name"])
            src = bistatic.sigmf_source(scn.recordings[i], rx_time=False,
                                        length_multiple=int(round(det.hop_s() * fs)))
            canc = bistatic.multicit_canceller(fs, m)
            # the first sample at GPS second GPS_S + 0.25 s: tags_strobe tags its item n (n, 2n,
            # ...); skipping n items puts the first tag on item 0 and the next after the file
            n = src.num_samples + 1
            gps = pmt.make_tuple(pmt.from_uint64(GPS_S), pmt.from_double(0.25))
            strobe = blocks.tags_strobe(gr.sizeof_gr_complex, gps, n, pmt.intern("rx_time"))
            skip = blocks.skiphead(gr.sizeof_gr_complex, n)
            add = blocks.add_cc()  # zeros plus the tag onto the reference channel
            tb.connect((src, 0), (add, 0))
            tb.connect(strobe, skip, (add, 1))
            tb.connect(add, (canc, 0))
            for k in range(1, m + 1):
                tb.connect((src, k), (canc, k))
            for k in range(m + 1):
                tb.connect((canc, k), (det, k))
            tb.connect(det, blocks.null_sink(gr.sizeof_float * det.doppler_bins()))
            tb.msg_connect(det, "detections", trk, "detections")
        tb.run()
        snk.close()
        self.assertGreater(snk.rows, 50)
        # to within the detector's decimation delay (1.8 ms), which the tracker does not know
        self.assertAlmostEqual(trk.engine.time_origin_s, GPS_S + 0.25, delta=3e-3)
        # the CSV keeps the absolute time: abs_time_s = time_s + the GPS time of time 0
        rows = evaluate.read_track(out)
        np.testing.assert_allclose(rows["abs_time_s"] - rows["time_s"],
                                   trk.engine.time_origin_s, atol=2e-6)
        # as good as the recordings tracked in their own time (the CLI): the 1.8 ms left in the
        # origin moves the track by < 2 cm at the drone's <= 10 m/s
        ref = os.path.join(self.tmp, "plain.csv")
        # the graph above has no array calibrator: the CLI's track without it
        cli("track", self.scenario, "--out", ref, "--no-calibrate")
        self.assertLess(self.p90(out), 1.0)
        self.assertLess(abs(self.p90(out) - self.p90(ref)), 0.02)

    def test_calibration_costs_nothing_on_ideal_arrays(self):
        """The simulator's arrays here are ideal (no phase errors): the calibration from the
        direct path (on by default) finds them aligned to within its accuracy (rx2's element
        1 estimated +0.7 deg off, from clutter near the direct path) and leaves the snapshots
        as they are, so the track is as good as without it: p90 0.011 m against 0.010 m
        (dividing by the estimate: 0.057 m)."""
        cal = os.path.join(self.tmp, "calibrated.csv")
        raw = os.path.join(self.tmp, "uncalibrated.csv")
        cli("track", self.scenario, "--out", cal)
        cli("track", self.scenario, "--out", raw, "--no-calibrate")
        self.assertLess(self.p90(cal), self.p90(raw) + 0.01)

    def shifted_copy(self, name, datetimes):
        """The scenario with rx2's first 0.5 s cut off; core:datetime per receiver (or None)."""
        d = os.path.join(self.tmp, name)
        shutil.copytree(self.sim, d)
        r2 = sigmf_io.SigmfRecording(os.path.join(d, "rx2.sigmf-meta"))
        frame = sigmf_io.DATATYPES[r2.datatype] * r2.num_channels
        cut = int(0.5 * r2.sample_rate_hz)
        raw = np.fromfile(r2.data_path, np.uint8, offset=cut * frame)
        raw.tofile(r2.data_path)
        for rx, dt in zip(("rx1", "rx2"), datetimes):
            p = os.path.join(d, rx + ".sigmf-meta")
            with open(p) as f:
                meta = json.load(f)
            if dt:
                meta["captures"][0]["core:datetime"] = dt
            for a in meta["annotations"]:
                if rx == "rx2" and a.get("core:label") == "recording":
                    a["core:sample_count"] -= cut
            with open(p, "w") as f:
                json.dump(meta, f)
        return os.path.join(d, "scenario.yml")

    def test_sigmf_datetime_aligns_receivers(self):
        aligned = self.shifted_copy("aligned", (DATETIME, LATER))
        naive = self.shifted_copy("naive", (None, None))
        # run from another working directory with relative paths, as a user does
        cli("track", os.path.relpath(aligned, self.tmp), "--out", "aligned.csv", cwd=self.tmp)
        cli("track", os.path.relpath(naive, self.tmp), "--out", "naive.csv", cwd=self.tmp)
        ref = os.path.join(self.tmp, "ref.csv")
        cli("track", self.scenario, "--out", ref)
        e_aligned = self.p90(os.path.join(self.tmp, "aligned.csv"))
        e_ref = self.p90(ref)
        # aligned: as good as the uncut recordings (rx2 only misses its first 0.5 s)
        self.assertLess(e_aligned, max(2 * e_ref, e_ref + 0.1))
        # the time base itself, against the simulator's truth Doppler (from its path phases):
        # rx2's Doppler in the aligned track is at the truth's times; taken as starting
        # together, it is 0.5 s late (the tracker may still absorb that in the positions)
        d_aligned = self.rx2_doppler_error_hz(os.path.join(self.tmp, "aligned.csv"))
        d_naive = self.rx2_doppler_error_hz(os.path.join(self.tmp, "naive.csv"))
        print(f"rx2 Doppler error p90: aligned {d_aligned:.3f} Hz, naive {d_naive:.3f} Hz; "
              f"position p90 aligned {e_aligned:.3f} m, uncut {e_ref:.3f} m")
        self.assertLess(d_aligned, 1.0)
        self.assertGreater(d_naive, 2 * d_aligned)

    def rx2_doppler_error_hz(self, track_csv):
        """p90 of |rx2's Doppler in the track - the truth's| over the hops rx2 detected."""
        rows = evaluate.read_track(track_csv)
        truth = evaluate.read_truth(self.truth)
        f = np.interp(rows["time_s"], truth["time_s"], truth["doppler_hz"]["rx2"])
        err = np.abs(rows["doppler_hz"]["rx2"] - f)
        return float(np.percentile(err[np.isfinite(err)], 90))

    def test_datetime_only_on_one_receiver_says_so(self):
        scenario = self.shifted_copy("half", (DATETIME, None))
        p = cli("track", scenario, "--out", os.path.join(self.tmp, "half.csv"))
        lines = [l for l in p.stderr.splitlines() if "core:datetime" in l]
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertIn("rx2.sigmf-meta", lines[0])


class test_tracker_time_origin(unittest.TestCase):
    def test_device_time_is_moved_to_time_zero(self):
        # the same detections in stream time and in GPS time: the same rows, and the origin.
        # Hop indices as the detector counts them: its hop k's window centre is
        # (k + 1) hop_s - window_s / 2 after the first sample (the first full window is hop 9)
        fixtures = importlib.import_module("gnuradio.bistatic.qa_fixtures")
        from gnuradio.bistatic.tracking.engine import Tracker
        rx = fixtures.preset_receivers(num_elements=4)
        traj = fixtures.preset_trajectory("u-shape")
        dets = [dataclasses.replace(d, hop_index=d.hop_index + 9)
                for d in fixtures.synthesize_detections(rx, traj, doppler_sigma_hz=0.2, seed=3)]
        p0 = traj.position(0.0)
        plain = Tracker(rx, "fusion", p0, offline=True).run(dets)
        shifted = [dataclasses.replace(d, time_s=d.time_s + GPS_S + 0.25) for d in dets]
        t = Tracker(rx, "fusion", p0, offline=True)
        rows = t.run(shifted)
        self.assertAlmostEqual(t.time_origin_s, GPS_S + 0.25, delta=1e-6)
        # the rows keep the absolute time; without device time it is the row time
        np.testing.assert_allclose([r.abs_time_s for r in rows],
                                   [r.time_s + GPS_S + 0.25 for r in plain], atol=1e-6)
        self.assertEqual([r.abs_time_s for r in plain], [r.time_s for r in plain])
        self.assertGreater(len(rows), 50)
        self.assertEqual(len(rows), len(plain))
        np.testing.assert_allclose([r.time_s for r in rows], [r.time_s for r in plain], atol=1e-6)
        np.testing.assert_allclose([r.x_m for r in rows], [r.x_m for r in plain], atol=1e-3)
        np.testing.assert_allclose([r.y_m for r in rows], [r.y_m for r in plain], atol=1e-3)


if __name__ == "__main__":
    unittest.main()
