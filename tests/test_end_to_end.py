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
from gnuradio.bistatic.testing import main, needs_shared_data

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(SOURCE, "..", "shared"))
CAPTURE = os.path.join(SHARED, "data", "f1860_s1.92_g0_1s_strong.bin")


def cli(*args, check=True):
    p = subprocess.run([sys.executable, "-m", "gnuradio.bistatic.cli", *args],
                       capture_output=True, text=True, timeout=900)
    if check and p.returncode != 0:
        raise AssertionError(f"gr-bistatic {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def load(path, parse=None):
    with open(path, encoding="utf-8") as f:
        return parse(f) if parse else f.read()


def save(path, dump_or_text, obj=None):
    with open(path, "w", encoding="utf-8") as f:
        if obj is None:
            f.write(dump_or_text)
        else:
            dump_or_text(obj, f)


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
        sc = load(self.scenario, yaml.safe_load)
        sc["receivers"] = sc["receivers"][:1]
        for rx in sc["receivers"]:
            rx["recording"] = os.path.join(self.sim, rx["recording"])
        save(bad, yaml.safe_dump, sc)
        p = cli("track", bad, check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertIn("one_rx.yml", p.stderr)

    def bad_copy(self, name, edit):
        """A copy of the simulated scenario with edit(folder) applied; returns its scenario."""
        folder = os.path.join(self.tmp, name)
        shutil.copytree(self.sim, folder)
        edit(folder)
        return os.path.join(folder, "scenario.yml")

    def assertOneLineFailure(self, scenario, *expected):
        p = cli("track", scenario, "--out", os.path.join(os.path.dirname(scenario), "t.csv"),
                check=False)
        self.assertNotEqual(p.returncode, 0, p.stdout)
        self.assertNotIn("Traceback", p.stderr)
        lines = [l for l in p.stderr.strip().splitlines() if l.startswith("gr-bistatic: error")]
        self.assertEqual(len(lines), 1, p.stderr)
        for e in expected:
            self.assertIn(e, lines[0])
        return p

    def edit_meta(self, folder, change, name="rx2"):
        path = os.path.join(folder, name + ".sigmf-meta")
        meta = load(path, json.load)
        change(meta)
        save(path, json.dump, meta)

    def test_bad_recordings_are_one_line_errors(self):
        def malformed(f):
            save(os.path.join(f, "rx2.sigmf-meta"), "{not json")
        cases = [
            ("malformed", malformed, ("rx2.sigmf-meta",)),
            ("datatype", lambda f: self.edit_meta(
                f, lambda m: m["global"].update({"core:datatype": "cu8"})), ("rx2.sigmf-meta", "cu8")),
            ("no_rate", lambda f: self.edit_meta(
                f, lambda m: m["global"].pop("core:sample_rate")), ("rx2.sigmf-meta", "sample_rate")),
            ("rates", lambda f: self.edit_meta(
                f, lambda m: m["global"].update({"core:sample_rate": 1.92e6})), ("sample rates",)),
            ("channels", lambda f: self.edit_meta(
                f, lambda m: m["global"].update({"core:num_channels": 3})), ("rx2",)),
            ("no_data", lambda f: os.remove(os.path.join(f, "rx2.sigmf-data")), ("rx2.sigmf-data",)),
        ]
        for name, edit, expected in cases:
            with self.subTest(name):
                self.assertOneLineFailure(self.bad_copy(name, edit), *expected)

    def test_scenario_without_receivers_is_refused(self):
        bad = os.path.join(self.tmp, "empty.yml")
        save(bad, "target: {initial_position_m: [0, 20]}\n")
        self.assertOneLineFailure(bad, "empty.yml", "no receivers")

    def test_nan_samples_track_written_then_nonzero_exit(self):
        def nan_rx1(folder):
            from gnuradio.bistatic.sigmf_io import SigmfRecording
            rec = SigmfRecording(os.path.join(folder, "rx1.sigmf-meta"))
            x = rec.read(0, rec.num_samples)
            x[:, int(3.0 * rec.sample_rate_hz):int(3.1 * rec.sample_rate_hz)] = np.nan
            x.T.astype(np.complex64).tofile(os.path.join(folder, "rx1.sigmf-data"))
            self.edit_meta(folder, lambda m: m["global"].update({"core:datatype": "cf32_le"}), "rx1")
        scenario = self.bad_copy("nan", nan_rx1)
        self.assertOneLineFailure(scenario, "rx1.sigmf-data", "NaN")
        out = os.path.join(os.path.dirname(scenario), "t.csv")
        rows = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding="utf-8")
        self.assertGreater(len(rows), 100)          # the track was written, and is sane
        self.assertTrue(np.all(np.isfinite(rows["x_m"])))
        self.assertLess(stats(out, self.truth)["p90"], 0.5)

    def test_unknown_scenario_key_is_a_one_line_warning(self):
        import yaml
        def extra(folder):
            path = os.path.join(folder, "scenario.yml")
            sc = load(path, yaml.safe_load)
            sc["weather"] = "rain"
            save(path, yaml.safe_dump, sc)
        scenario = self.bad_copy("unknown_key", extra)
        p = cli("track", scenario, "--out", os.path.join(os.path.dirname(scenario), "t.csv"))
        warn = [l for l in p.stderr.splitlines() if "weather" in l]
        self.assertEqual(len(warn), 1, p.stderr)
        self.assertTrue(warn[0].startswith("gr-bistatic: warning:"), p.stderr)

    @needs_shared_data(CAPTURE)
    def test_real_lte_capture_as_illuminator(self):
        sim = os.path.join(self.tmp, "capture")
        cli("simulate", "--preset", "triangle", "--duration", "6", "--elements", "4",
            "--illuminator", f"capture:{CAPTURE}", "--out", sim)
        out = os.path.join(sim, "track.csv")
        cli("track", os.path.join(sim, "scenario.yml"), "--out", out)
        self.assertLess(stats(out, os.path.join(sim, "truth.csv"))["p90"], 0.5)


if __name__ == "__main__":
    main()
