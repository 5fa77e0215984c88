#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""`gr-bistatic` as a user runs it: a subprocess in a temporary working directory that is not
the checkout, relative paths, bad input of every kind, a real SIGINT."""

import json
import os
import pty
import re
import shutil
import signal
import subprocess
import time
import unittest

import numpy as np
import yaml
from gnuradio.bistatic.testing import SimulatedScene, cli, cli_command

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR",
                        os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def interruptible(*args, cwd):
    """The command started as from a terminal: SIGINT at its default (a test runner started in
    the background hands its children SIGINT ignored, and Python then keeps it ignored)."""
    return subprocess.Popen(cli_command(*args), cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def read_track(path):
    return np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True, dtype=None,
                                       encoding="utf-8"))


def p90(cwd, track, truth):
    out = cli("evaluate", "--track", track, "--truth", truth, cwd=cwd).stdout
    return float(out.split("p90=")[1].split()[0])


class CliCase(SimulatedScene):
    """A temporary working directory per class (its SCENES simulated there); `self.run_cli`
    runs there."""
    PREFIX = "bistatic_cli_"

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.cwd = cls.tmp
        assert not os.path.realpath(cls.cwd).startswith(os.path.realpath(SOURCE))

    def run_cli(self, *args, **kw):
        return cli(*args, cwd=self.cwd, **kw)

    def assertOneLine(self, p, *expected, code=None, prefix="gr-bistatic: error:",
                      warnings_too=False):
        """p failed (or exited `code`) with exactly one line on stderr holding `expected`
        (warnings_too: besides one-line warnings)."""
        if code is None:
            self.assertNotEqual(p.returncode, 0, p.stdout)
        else:
            self.assertEqual(p.returncode, code, p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        lines = p.stderr.strip().splitlines()
        if warnings_too:
            lines = [l for l in lines if not l.startswith("gr-bistatic: warning: ")]
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertTrue(lines[0].startswith(prefix), lines[0])
        for e in expected:
            self.assertIn(e, lines[0])
        return lines[0]


class test_paths(CliCase):
    """Command-line paths relative to the working directory, scenario paths relative to the
    scenario file (issue 10 item 1)."""

    def test_relative_paths_everywhere(self):
        os.makedirs(os.path.join(self.cwd, "work"))
        work = os.path.join(self.cwd, "work")
        cli("simulate", "--duration", "3", "--elements", "1", "--out", "rel/dir", cwd=self.cwd)
        text = open(os.path.join(self.cwd, "rel", "dir", "scenario.yml")).read()
        self.assertIn("recording: rx1.sigmf-meta", text)  # beside the YAML, relative to it
        # from another folder, a scenario given relative to it, --out into folders not there
        p = cli("track", "../rel/dir/scenario.yml", "--out", "out/t.csv", cwd=work)
        self.assertIn("wrote out/t.csv", p.stdout)
        rows = read_track(os.path.join(work, "out", "t.csv"))
        self.assertGreater(len(rows), 40)  # (3 s - one 0.5 s window) / 0.05 s hops = 50
        self.assertLess(p90(work, "out/t.csv", "../rel/dir/truth.csv"), 0.5)
        p = cli("evaluate", "--track", "out/t.csv", "--truth", "../rel/dir/truth.csv",
                "--report", "rep", cwd=work)
        self.assertTrue(os.path.exists(os.path.join(work, "rep", "report.md")), p.stdout)
        # the scenario still reads when the folder moves: nothing in it names the old place
        shutil.move(os.path.join(self.cwd, "rel"), os.path.join(self.cwd, "moved"))
        cli("track", "../moved/dir/scenario.yml", "--out", "t2.csv", cwd=work)

    def test_demo_as_the_readme_runs_it(self):
        p = cli("demo", "--duration", "4", "--elements", "2", "--out", "rel/demo", cwd=self.cwd)
        report = os.path.join(self.cwd, "rel", "demo", "report", "report.md")
        self.assertTrue(os.path.exists(report), p.stdout + p.stderr)
        self.assertIn("report:", p.stdout)
        table = [l for l in p.stdout.splitlines() if l.startswith(("u-shape", "triangle"))]
        self.assertEqual(len(table), 12, p.stdout)       # 2 trajectories x 6 cases
        for line in table:
            p50, p90_m, max_m = map(float, line.split()[-3:])
            self.assertTrue(0 <= p50 <= p90_m <= max_m, line)
            if "known start" in line and ("fusion" in line or "paper" in line):
                self.assertLess(p90_m, 1.0, line)        # the scene's truth, decimetres


class test_bad_input(CliCase):
    """Every bad input a user meets, one table: one line on stderr naming the file and the
    problem, no traceback, non-zero exit; the track written where it is still valid."""

    SCENES = {"sim": ["--duration", "3", "--elements", "1", "--datatype", "cf32_le"]}

    def copy(self, name):
        folder = os.path.join(self.cwd, name)
        shutil.copytree(self.sim, folder)
        return folder

    @staticmethod
    def edit_meta(folder, change, rx="rx2"):
        path = os.path.join(folder, rx + ".sigmf-meta")
        with open(path) as f:
            meta = json.load(f)
        change(meta)
        with open(path, "w") as f:
            json.dump(meta, f)

    @staticmethod
    def edit_scenario(folder, change):
        path = os.path.join(folder, "scenario.yml")
        with open(path) as f:
            sc = yaml.safe_load(f)
        change(sc)
        with open(path, "w") as f:
            yaml.safe_dump(sc, f)

    @staticmethod
    def drop_annotation(meta):
        meta["annotations"] = []

    # each case: edit(folder), the words the one error line must hold, whether a track is
    # still written (then its rows are checked)
    def cases(self):
        def data(f, rx="rx2"):
            return os.path.join(f, rx + ".sigmf-data")

        def dir_for_data(f):
            os.remove(data(f))
            os.mkdir(data(f))

        def malformed(f):
            with open(os.path.join(f, "rx2.sigmf-meta"), "w") as fh:
                fh.write("{not json")

        def partial_last_sample(f):
            self.edit_meta(f, self.drop_annotation)
            with open(data(f), "ab") as fh:
                fh.write(b"\0" * 3)          # less than one value: a cut recording

        def seven_channels(f):            # the metadata of another recorder over 2 channels
            def change(m):
                self.drop_annotation(m)
                m["global"]["core:num_channels"] = 7
            self.edit_meta(f, change)

        def one_receiver(f):
            self.edit_scenario(f, lambda sc: sc.update(receivers=sc["receivers"][:1]))

        def same_recording(f):
            self.edit_scenario(f, lambda sc: sc["receivers"][1].update(
                recording=sc["receivers"][0]["recording"]))

        def nan_stretch(f):
            x = np.fromfile(data(f, "rx1"), np.complex64)
            fs = 2.5e6
            x[2 * int(1.5 * fs):2 * int(1.6 * fs)] = np.nan      # 0.1 s, both channels
            x.tofile(data(f, "rx1"))

        def dead_surveillance(f):
            x = np.fromfile(data(f), np.complex64).reshape(-1, 2)
            x[:, 1] = 0
            x.tofile(data(f))

        def short(f):
            for rx in ("rx1", "rx2"):
                x = np.fromfile(data(f, rx), np.complex64)[: 2 * int(0.3 * 2.5e6)]
                x.tofile(data(f, rx))
                self.edit_meta(f, self.drop_annotation, rx)

        def truncated(f):
            with open(data(f), "r+b") as fh:
                fh.truncate(os.path.getsize(data(f)) // 3)

        def no_receivers(f):
            self.edit_scenario(f, lambda sc: sc.pop("receivers"))

        return [
            ("truncated data", truncated, ("rx2.sigmf-data", "truncated"), False),
            ("no receivers", no_receivers, ("scenario.yml", "no receivers"), False),
            ("missing data", lambda f: os.remove(data(f)), ("rx2.sigmf-data", "not found"), False),
            ("directory as data", dir_for_data, ("rx2.sigmf-data",), False),
            ("malformed metadata", malformed, ("rx2.sigmf-meta", "JSON"), False),
            ("incomplete metadata", lambda f: self.edit_meta(
                f, lambda m: m["global"].pop("core:sample_rate")),
             ("rx2.sigmf-meta", "sample_rate"), False),
            ("no captures", lambda f: self.edit_meta(f, lambda m: m.pop("captures")),
             ("rx2.sigmf-meta", "captures"), False),
            ("unknown datatype", lambda f: self.edit_meta(
                f, lambda m: m["global"].update({"core:datatype": "cu8"})),
             ("rx2.sigmf-meta", "cu8"), False),
            ("channel count not dividing", seven_channels,
             ("rx2.sigmf-data", "7 channels"), False),
            ("different sample rates", lambda f: self.edit_meta(
                f, lambda m: m["global"].update({"core:sample_rate": 1.92e6})),
             ("scenario.yml", "sample rates"), False),
            ("one receiver", one_receiver, ("scenario.yml", "one receiver"), False),
            ("same recording twice", same_recording,
             ("scenario.yml", "rx1", "rx2", "same recording"), False),
            ("shorter than a CAF window", short, ("rx1.sigmf-meta", "CAF window"), False),
            ("dead surveillance channel", dead_surveillance,
             ("rx2", "no detection", "cable"), False),
            ("NaN stretch", nan_stretch, ("rx1.sigmf-data", "NaN"), True),
        ]

    def test_every_bad_input(self):
        for name, edit, expected, tracked in self.cases():
            with self.subTest(name):
                folder = self.copy(name.replace(" ", "_"))
                edit(folder)
                rel = os.path.relpath(folder, self.cwd)
                p = self.run_cli("track", f"{rel}/scenario.yml", "--out", f"{rel}/t.csv",
                                 check=False)
                # a receiver that saw nothing is also warned about by its gap filler
                self.assertOneLine(p, *expected, warnings_too=name == "dead surveillance channel")
                if tracked:   # tracks through: the rows are there, sane, the windows flagged
                    rows = read_track(os.path.join(folder, "t.csv"))
                    self.assertGreater(len(rows), 40)
                    flagged = [t for t, f in zip(rows["time_s"], rows["flags"]) if "invalid" in f]
                    self.assertTrue(flagged, "no row flags the NaN windows")
                    self.assertTrue(all(1.0 <= t <= 2.4 for t in flagged), flagged)
                    self.assertLess(p90(self.cwd, f"{rel}/t.csv", "sim/truth.csv"), 0.5)

    def test_partial_last_sample_is_a_warning(self):
        folder = self.copy("partial")
        self.edit_meta(folder, self.drop_annotation)
        with open(os.path.join(folder, "rx2.sigmf-data"), "ab") as fh:
            fh.write(b"\0" * 3)
        p = self.run_cli("track", "partial/scenario.yml", "--out", "partial/t.csv")
        warn = [l for l in p.stderr.splitlines() if "rx2.sigmf-data" in l]
        self.assertEqual(len(warn), 1, p.stderr)
        self.assertTrue(warn[0].startswith("gr-bistatic: warning:"), warn[0])
        self.assertIn("partial last sample", warn[0])
        self.assertGreater(len(read_track(os.path.join(folder, "t.csv"))), 40)

    def test_missing_scenario(self):
        self.assertOneLine(self.run_cli("track", "nope.yml", check=False), "nope.yml")


class test_options(CliCase):
    """Issue 11 item 10: --debug after the subcommand, --version, one warning format."""

    def test_version(self):
        p = self.run_cli("--version")
        self.assertRegex(p.stdout.strip(), r"^gr-bistatic \d+\.\d+\.\d+\.\d+$")

    def test_debug_after_the_subcommand(self):
        for args in (("--debug", "track", "nope.yml"), ("track", "nope.yml", "--debug")):
            with self.subTest(args=args):
                p = self.run_cli(*args, check=False)
                self.assertNotEqual(p.returncode, 0)
                self.assertIn("Traceback", p.stderr)   # --debug shows it

    def test_one_warning_format(self):
        self.run_cli("simulate", "--duration", "1", "--elements", "1", "--out", "w")
        with open(os.path.join(self.cwd, "w", "scenario.yml"), "a") as f:
            f.write("weather: rain\n")
        p = self.run_cli("track", "w/scenario.yml", "--out", "w/t.csv", "--raster-dir", "w/r",
                         check=False)
        warnings = [l for l in p.stderr.splitlines() if "warning" in l.lower()]
        self.assertTrue(warnings, p.stderr)
        for line in warnings:
            self.assertTrue(line.startswith("gr-bistatic: warning: "), line)


class test_interrupt(CliCase):
    """A real SIGINT to a running command (issue 10 item 3)."""

    SCENES = {"long": ["--duration", "24", "--elements", "1"]}

    def wait_for_progress(self, path, ready, size=False, timeout_s=120):
        """Until ready(the file's size, or its number of lines) holds."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if os.path.exists(path):
                with open(path, "rb") as f:
                    if ready(os.path.getsize(path) if size else f.read().count(b"\n")):
                        return
            time.sleep(0.05)
        self.fail(f"{path}: no progress in {timeout_s} s")

    def test_sigint_during_track_keeps_the_rows(self):
        # SIGINT after about 3 s of the 24 s recording, whatever the machine's speed: the
        # receivers' rasters stream to disk hop by hop, so their size says how far it got;
        # the track reaches only as far as the slowest receiver (on a loaded machine one
        # chain may run seconds behind the other), so every receiver's raster is waited for
        self.run_cli("track", "long/scenario.yml", "--out", "full.csv", "--raster-dir", "full")
        full_bytes = os.path.getsize(os.path.join(self.cwd, "full", "rx1_caf_db.f32"))
        proc = interruptible("track", "long/scenario.yml", "--out", "t.csv", "--raster-dir",
                             "part", cwd=self.cwd)
        for rx in ("rx1", "rx2"):
            self.wait_for_progress(os.path.join(self.cwd, "part", f"{rx}_caf_db.f32"),
                                   lambda n: n >= full_bytes / 8, size=True)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        self.assertEqual(proc.returncode, 130, err)
        self.assertNotIn("Traceback", err)
        lines = err.strip().splitlines()
        self.assertEqual(len(lines), 1, err)
        self.assertIn("interrupted", lines[0])
        self.assertIn("t.csv", lines[0])
        rows = read_track(os.path.join(self.cwd, "t.csv"))
        processed_s = float(lines[0].split("after ")[1].split()[0])
        self.assertLess(processed_s, 23.0, "interrupted too late to test anything")
        self.assertIn(f"keeps {len(rows)} rows", lines[0])
        self.assertGreater(len(rows), 10)
        # rows up to about the time processed (the slowest receiver's), every one flagged
        self.assertLess(abs(rows["time_s"][-1] - processed_s), 1.0)
        self.assertTrue(all("interrupted" in f for f in rows["flags"]))
        self.assertLess(p90(self.cwd, "t.csv", "long/truth.csv"), 1.0)

    def test_sigint_during_simulate_leaves_a_scenario(self):
        proc = interruptible("simulate", "--duration", "60", "--elements", "1", "--out", "cut",
                             cwd=self.cwd)
        # at least 1 s of the 2-channel ci16 recording written (4 bytes a value)
        self.wait_for_progress(os.path.join(self.cwd, "cut", "rx2.sigmf-data"),
                               lambda n: n > 2.5e6 * 2 * 4, size=True)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        self.assertEqual(proc.returncode, 130, err)
        lines = err.strip().splitlines()
        self.assertEqual(len(lines), 1, err)
        self.assertIn("cut/scenario.yml", lines[0])
        written_s = float(lines[0].split("recorded")[0].split()[-2])
        self.assertGreater(written_s, 0.6)
        # what was written is a complete, trackable recording
        p = self.run_cli("track", "cut/scenario.yml", "--out", "cut/t.csv")
        # the receivers' recordings end within a simulation block of each other
        tracked_s = float(p.stdout.split(" s of recording")[0].split()[-1])
        self.assertAlmostEqual(tracked_s, written_s, delta=0.15)
        truth = np.genfromtxt(os.path.join(self.cwd, "cut", "truth.csv"), delimiter=",",
                              names=True)
        self.assertAlmostEqual(truth["time_s"][-1], written_s, delta=0.06)

    def test_progress_rate_plausible_from_the_first_print(self):
        # in a terminal (a pty: tqdm draws only there), as a user watches it; the first rate
        # once read 155131.79 s/s (counted from a near-zero time span). Two 1-element receivers
        # at 2.5 MS/s cannot be processed faster than ~100 s/s on any machine: a bar that says
        # more is counting from the wrong time
        master, slave = pty.openpty()
        proc = subprocess.Popen(cli_command("track", "long/scenario.yml", "--out", "p.csv"),
                                cwd=self.cwd, stdout=subprocess.PIPE, stderr=slave)
        os.close(slave)
        chunks = []
        while True:
            try:
                b = os.read(master, 4096)
            except OSError:   # EIO: the command closed the terminal
                break
            if not b:
                break
            chunks.append(b)
        out = proc.communicate(timeout=300)[0].decode()
        os.close(master)
        self.assertEqual(proc.returncode, 0, out)
        bar = b"".join(chunks).decode(errors="replace")
        # "track:  40%|####      | 9.6/24.0 [00:02<00:03, 4.12s/s]" ("?s/s" before a rate is
        # known; below 1 s/s tqdm shows 1/rate, also "s/s" and also < 100)
        rates = [float(x) for x in re.findall(r"[\d.]+/24\.0 \[[^,\]]*, *([\d.]+)s/s\]", bar)]
        self.assertGreaterEqual(len(rates), 2, bar)
        self.assertTrue(all(0 < r < 100 for r in rates), rates)
        # the first rate shown is of the same order as those after it (the first half second
        # runs faster while the buffers fill: 4x the median under load; counted from a zero
        # time span it read 10x, and 155131 s/s once)
        self.assertLess(rates[0], 7 * float(np.median(rates[1:])), rates)


class test_no_start_from_aoa(CliCase):
    """`--start aoa` when the arrays' bearings never cross (issue 10 item 2): both receivers'
    second element a copy of the first, so every AoA is broadside (90 deg) from two arrays on
    one axis line: parallel rays on every side pairing."""
    SCENES = {"par": ["--duration", "4", "--elements", "2"]}

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        for rx in ("rx1", "rx2"):
            with open(os.path.join(cls.cwd, "par", rx + ".sigmf-meta")) as f:
                g = json.load(f)["global"]
            assert g["core:datatype"] == "ci16_le" and g["core:num_channels"] == 3, g
            a = np.memmap(os.path.join(cls.cwd, "par", rx + ".sigmf-data"), np.int16,
                          "r+").reshape(-1, 3, 2)
            a[:, 2, :] = a[:, 1, :]
            a.flush()
            del a

    def test_start_not_found_is_an_error(self):
        with open(os.path.join(self.cwd, "par", "scenario.yml")) as f:
            axes = [r["array"]["axis_deg"] for r in yaml.safe_load(f)["receivers"]]
        self.assertEqual(axes, [0.0, 0.0])   # both arrays along the x axis: parallel broadsides
        p = self.run_cli("track", "par/scenario.yml", "--start", "aoa", "--out", "aoa/t.csv",
                         check=False)
        self.assertOneLine(p, "no track", "start could not be found from AoA",
                           "initial_position_m", warnings_too=True)
        with open(os.path.join(self.cwd, "aoa", "t.csv")) as f:
            self.assertEqual(len(f.read().splitlines()), 1)   # the header: no row to keep
        # the detections were there: the baseline (no AoA at all) tracks the same files from
        # the scenario's start (paper and fusion do not: their gap filler checks the first
        # detection's AoA against the start)
        p = self.run_cli("track", "par/scenario.yml", "--method", "baseline", "--start",
                         "scenario", "--out", "k.csv")
        self.assertGreater(len(read_track(os.path.join(self.cwd, "k.csv"))), 40)


if __name__ == "__main__":
    unittest.main()
