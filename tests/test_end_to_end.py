#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line end to end: simulate -> track -> evaluate against the truth (the bad-input
contract is tests/test_cli.py), and the blocks in a user's own flowgraph."""

import json
import os
import shutil
import tempfile
import unittest

import numpy as np
from gnuradio.bistatic.testing import SimulatedScene, cli, main, needs_shared_data

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(SOURCE, "..", "shared"))
CAPTURE = os.path.join(SHARED, "data", "f1860_s1.92_g0_1s_strong.bin")


def load(path, parse=None):
    with open(path, encoding="utf-8") as f:
        return parse(f) if parse else f.read()


def stats(track, truth):
    out = cli("evaluate", "--track", track, "--truth", truth).stdout
    return {k: float(v.split()[0]) for k, v in
            (kv.split("=") for kv in out.split("  ") if "=" in kv)}


class test_end_to_end(SimulatedScene):
    PREFIX = "bistatic_e2e_"
    SCENES = {"sim": ["--preset", "u-shape", "--duration", "8", "--elements", "4"]}

    def test_simulate_writes_the_contract(self):
        metas = sorted(f for f in os.listdir(self.sim) if f.endswith(".sigmf-meta"))
        self.assertEqual(len(metas), 2)
        for m in metas:
            meta = load(os.path.join(self.sim, m), json.load)
            self.assertIn(meta["global"]["core:datatype"], ("cf32_le", "ci16_le"))
            self.assertEqual(meta["global"]["core:num_channels"], 5)
            self.assertGreater(meta["captures"][0]["core:frequency"], 1e9)
        truth = np.genfromtxt(self.truth, delimiter=",", names=True)
        self.assertAlmostEqual(float(np.median(np.diff(truth["time_s"]))), 0.01, places=6)

    def test_track_known_start_fusion(self):
        out = os.path.join(self.tmp, "fusion.csv")
        p = cli("track", self.scenario, "--out", out)
        self.assertIn("x real time", p.stdout)
        header = load(out).splitlines()[0].split(",")
        self.assertEqual(header[:5], ["time_s", "x_m", "y_m", "vx_mps", "vy_mps"])
        self.assertEqual(header[-1], "flags")
        self.assertLess(stats(out, self.truth)["p90"], 0.3)

    def test_track_paper_method_known_start(self):
        out = os.path.join(self.tmp, "paper.csv")
        cli("track", self.scenario, "--out", out, "--method", "paper")
        self.assertLess(stats(out, self.truth)["p90"], 0.5)

    def test_track_start_from_aoa(self):
        out = os.path.join(self.tmp, "fusion_aoa.csv")
        cli("track", self.scenario, "--out", out, "--start", "aoa")
        self.assertLess(stats(out, self.truth)["p90"], 0.7)

    @needs_shared_data(CAPTURE)
    def test_real_lte_capture_as_illuminator(self):
        sim = os.path.join(self.tmp, "capture")
        cli("simulate", "--preset", "triangle", "--duration", "6", "--elements", "4",
            "--illuminator", f"capture:{CAPTURE}", "--out", sim)
        out = os.path.join(sim, "track.csv")
        cli("track", os.path.join(sim, "scenario.yml"), "--out", out)
        self.assertLess(stats(out, os.path.join(sim, "truth.csv"))["p90"], 0.5)


class test_user_flowgraph(unittest.TestCase):
    """The blocks as a user combines them (issue 11): raw interleaved files through
    blocks.file_source -> multicit_canceller -> caf_detector -> tracker -> track_sink. Nothing
    marks the end of the streams but the sources ending (no eos tag), and nothing of ours is
    called after run(): the tracker and the sink must flush by themselves."""

    @classmethod
    def setUpClass(cls):
        from gnuradio.bistatic import read_scenario, simulate
        cls.tmp = tempfile.mkdtemp(prefix="bistatic_user_fg_")
        cls.duration_s = 4.0
        scenario = simulate.simulate(preset="u-shape", duration_s=cls.duration_s, elements=1,
                                     out_dir=cls.tmp, datatype="cf32_le")
        cls.scn = read_scenario(scenario)
        cls.truth = os.path.join(cls.tmp, "truth.csv")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def flowgraph(self, out_csv, offline, throttle_sps=None):
        from gnuradio import blocks, bistatic, gr
        tb = gr.top_block()
        fs = self.scn.sample_rate_hz
        trk = bistatic.tracker(self.scn.receivers, "fusion", self.scn.initial_position_m, 0.05,
                               offline)
        snk = bistatic.track_sink(out_csv, [rx["name"] for rx in self.scn.receivers])
        tb.msg_connect(trk, "track", snk, "track")
        for rx, meta in zip(self.scn.receivers, self.scn.recordings):
            m = rx["num_elements"]
            src = blocks.file_source(gr.sizeof_gr_complex, meta.replace("-meta", "-data"), False)
            split = blocks.deinterleave(gr.sizeof_gr_complex)
            canceller = bistatic.multicit_canceller(fs, m)
            detector = bistatic.caf_detector(fs, m, receiver=rx["name"])
            if throttle_sps:
                thr = blocks.throttle(gr.sizeof_gr_complex, throttle_sps * (m + 1))
                tb.connect(src, thr, split)
            else:
                tb.connect(src, split)
            for k in range(m + 1):
                tb.connect((split, k), (canceller, k), (detector, k))
            tb.connect(detector, blocks.null_sink(gr.sizeof_float * detector.doppler_bins()))
            tb.msg_connect(detector, "detections", trk, "detections")
        tb.tracker, tb.sink = trk, snk  # as GRC's generated code does: Python blocks live on
        return tb

    def track(self, out_csv):
        rows = np.genfromtxt(out_csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
        return np.atleast_1d(rows)

    def test_run_to_the_end_of_the_files(self):
        for offline in (True, False):
            with self.subTest(offline=offline):
                out = os.path.join(self.tmp, f"run_{offline}.csv")
                self.flowgraph(out, offline).run()
                rows = self.track(out)
                # a row every 0.05 s hop from the first full CAF window (0.5 s) to the end
                expected = (self.duration_s - 0.5) / 0.05
                self.assertGreater(len(rows), 0.9 * expected)
                self.assertGreater(rows["time_s"][-1], self.duration_s - 0.5)
                self.assertLess(stats(out, self.truth)["p90"], 0.5)

    def test_stop_keeps_the_rows(self):
        import time
        out = os.path.join(self.tmp, "stopped.csv")
        # paced at real time so that tb.stop() comes before the end of the recordings
        tb = self.flowgraph(out, True, throttle_sps=self.scn.sample_rate_hz)
        tb.start()
        deadline = time.monotonic() + 120
        while min(tb.tracker.hops.values()) < 30 and time.monotonic() < deadline:
            time.sleep(0.05)   # 1.5 s of hops from each receiver, then the stop button
        tb.stop()
        tb.wait()
        rows = self.track(out)
        self.assertGreater(len(rows), 20)
        self.assertLess(rows["time_s"][-1], self.duration_s - 0.5)
        self.assertTrue(all("interrupted" in str(f) for f in rows["flags"]))
        self.assertLess(stats(out, self.truth)["p90"], 0.5)


if __name__ == "__main__":
    main()
