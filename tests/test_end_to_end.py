#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line end to end: simulate -> track -> evaluate, and its bad-input contract."""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(SOURCE, "..", "shared"))
CAPTURE = os.path.join(SHARED, "data", "f1860_s1.92_g0_1s_strong.bin")


def cli(*args, check=True):
    p = subprocess.run([sys.executable, "-m", "gnuradio.bistatic.cli", *args],
                       capture_output=True, text=True, timeout=900)
    if check and p.returncode != 0:
        raise AssertionError(f"gr-bistatic {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def stats(track, truth):
    out = cli("evaluate", "--track", track, "--truth", truth).stdout
    return {k: float(v.split()[0]) for k, v in
            (kv.split("=") for kv in out.split("  ") if "=" in kv)}


class test_end_to_end(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bistatic_e2e_")
        cls.sim = os.path.join(cls.tmp, "sim")
        cli("simulate", "--preset", "u-shape", "--duration", "8", "--elements", "4",
            "--out", cls.sim)
        cls.scenario = os.path.join(cls.sim, "scenario.yml")
        cls.truth = os.path.join(cls.sim, "truth.csv")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_simulate_writes_the_contract(self):
        metas = sorted(f for f in os.listdir(self.sim) if f.endswith(".sigmf-meta"))
        self.assertEqual(len(metas), 2)
        for m in metas:
            meta = json.load(open(os.path.join(self.sim, m)))
            self.assertIn(meta["global"]["core:datatype"], ("cf32_le", "ci16_le"))
            self.assertEqual(meta["global"]["core:num_channels"], 5)
            self.assertGreater(meta["captures"][0]["core:frequency"], 1e9)
        truth = np.genfromtxt(self.truth, delimiter=",", names=True)
        self.assertAlmostEqual(float(np.median(np.diff(truth["time_s"]))), 0.01, places=6)

    def test_track_known_start_fusion(self):
        out = os.path.join(self.tmp, "fusion.csv")
        p = cli("track", self.scenario, "--out", out)
        self.assertIn("x real time", p.stdout)
        header = open(out).readline().strip().split(",")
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

    def test_missing_scenario_is_one_line(self):
        p = cli("track", os.path.join(self.tmp, "nope.yml"), check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertEqual(len(p.stderr.strip().splitlines()), 1, p.stderr)
        self.assertIn("nope.yml", p.stderr)

    def test_truncated_recording_is_one_line(self):
        bad = os.path.join(self.tmp, "truncated")
        shutil.copytree(self.sim, bad)
        data = sorted(f for f in os.listdir(bad) if f.endswith(".sigmf-data"))[0]
        path = os.path.join(bad, data)
        with open(path, "r+b") as f:
            f.truncate(os.path.getsize(path) // 3)
        p = cli("track", os.path.join(bad, "scenario.yml"), "--out",
                os.path.join(bad, "t.csv"), check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertIn(data.replace(".sigmf-data", ""), p.stderr)

    def test_scenario_with_one_receiver_is_refused(self):
        import yaml
        bad = os.path.join(self.tmp, "one_rx.yml")
        sc = yaml.safe_load(open(self.scenario))
        sc["receivers"] = sc["receivers"][:1]
        for rx in sc["receivers"]:
            rx["recording"] = os.path.join(self.sim, rx["recording"])
        yaml.safe_dump(sc, open(bad, "w"))
        p = cli("track", bad, check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertIn("one_rx.yml", p.stderr)

    @unittest.skipUnless(os.path.exists(CAPTURE), "real LTE capture not found")
    def test_real_lte_capture_as_illuminator(self):
        sim = os.path.join(self.tmp, "capture")
        cli("simulate", "--preset", "triangle", "--duration", "6", "--elements", "4",
            "--illuminator", f"capture:{CAPTURE}", "--out", sim)
        out = os.path.join(sim, "track.csv")
        cli("track", os.path.join(sim, "scenario.yml"), "--out", out)
        self.assertLess(stats(out, os.path.join(sim, "truth.csv"))["p90"], 0.5)


if __name__ == "__main__":
    unittest.main()
