#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The GRC flowgraphs of grc/: every one compiles with grcc; the compiled replay gives the CLI's
track byte for byte; the simulation GUI runs offscreen and its track follows the truth; the live
USRP graph without a device fails fast with a one-line error naming the device args."""

import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR",
                        os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GRC_DIR = os.path.join(SOURCE, "grc")
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable

# Runs a compiled Qt flowgraph in this process's Qt event loop: at least MIN_S seconds and until
# the track plot has rows (at most MAX_S), then stops it as its window close would, and prints
# the track plot's counters and the track's largest distance to the preset's truth.
GUI_DRIVER = r'''
import importlib.util, json, math, sys, time
import numpy as np
from PyQt5 import Qt
from gnuradio.bistatic import scene
path, cls_name, min_s, max_s = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
spec = importlib.util.spec_from_file_location(cls_name, path)
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
app = Qt.QApplication(sys.argv[:1])
tb = getattr(mod, cls_name)()
tb.start()
tb.show()
t0 = time.monotonic()
def poll():
    el = time.monotonic() - t0
    if (el >= min_s and tb.track_plot.rows_received > 0) or el >= max_s:
        tb.stop()
        tb.wait()
        app.quit()
timer = Qt.QTimer()
timer.timeout.connect(poll)
timer.start(200)
app.exec_()
snap = tb.track_plot.data.snapshot()
t, xy = snap["track_t"], snap["track_xy"]
truth = scene.preset_trajectory(tb.preset)
err = float(np.max(np.linalg.norm(xy - truth.position(t), axis=1))) if len(t) else math.nan
print(json.dumps({"elapsed_s": time.monotonic() - t0, "rows": tb.track_plot.rows_received,
                  "detections": tb.track_plot.detections_received,
                  "redraws": tb.track_plot.redraws, "bad": tb.track_plot.data.num_bad,
                  "track_s": float(t[-1] - t[0]) if len(t) else 0.0, "max_error_m": err,
                  "receivers": snap["names"]}))
'''


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def run(args, timeout, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout, **kw)


class test_flowgraphs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bistatic_fg_")
        cls.env = dict(os.environ)
        cls.env.setdefault("GRC_BLOCKS_PATH", GRC_DIR)
        # GRC loads its global block paths after GRC_BLOCKS_PATH, so an installed copy of our
        # yml would win over the source's: leave out the global folders that hold one
        from gnuradio import gr
        paths = gr.prefs().get_string("grc", "global_blocks_path", "").split(os.pathsep)
        cls.env.setdefault("GR_CONF_GRC_GLOBAL_BLOCKS_PATH", os.pathsep.join(
            p for p in paths if p and not glob.glob(os.path.join(p, "bistatic_*.block.yml"))))
        cls.env.setdefault("QT_QPA_PLATFORM", "offscreen")
        cls.env.setdefault("XDG_RUNTIME_DIR", cls.tmp)
        # the qt_gui graphs save their window geometry with QSettings: keep it out of $HOME
        cls.env["XDG_CONFIG_HOME"] = os.path.join(cls.tmp, "config")
        cls.out = os.path.join(cls.tmp, "compiled")
        os.makedirs(cls.out)
        cls.grcs = sorted(glob.glob(os.path.join(GRC_DIR, "*.grc")))
        cls.compiled = {}
        grcc = shutil.which("grcc") or "/usr/bin/grcc"
        for path in cls.grcs:
            p = run([grcc, "-o", cls.out, path], 120, env=cls.env)
            name = os.path.splitext(os.path.basename(path))[0]
            py = os.path.join(cls.out, name + ".py")
            cls.compiled[name] = (p, py if p.returncode == 0 and os.path.exists(py) else None)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def script(self, name):
        p, py = self.compiled.get(name, (None, None))
        if py is None:
            self.fail(f"{name}.grc did not compile:\n{p.stdout if p else ''}{p.stderr if p else ''}")
        return py

    # (a)
    def test_every_flowgraph_compiles(self):
        names = {os.path.splitext(os.path.basename(g))[0] for g in self.grcs}
        self.assertTrue({"bistatic_replay", "bistatic_simulation_gui",
                         "bistatic_live_usrp"} <= names, names)
        for name, (p, py) in self.compiled.items():
            with self.subTest(flowgraph=name):
                self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
                self.assertIsNotNone(py)
                compile(read_bytes(py), py, "exec")

    # (b)
    def test_replay_equals_cli_track(self):
        replay = self.script("bistatic_replay")
        sim = os.path.join(self.tmp, "sim")
        cli = [PYTHON, "-m", "gnuradio.bistatic.cli"]
        p = run(cli + ["simulate", "--preset", "triangle", "--duration", "4", "--elements", "2",
                       "--out", sim], 300, env=self.env)
        self.assertEqual(p.returncode, 0, p.stderr)
        scenario = os.path.join(sim, "scenario.yml")
        cli_csv, grc_csv = os.path.join(self.tmp, "cli.csv"), os.path.join(self.tmp, "grc.csv")
        p = run(cli + ["track", scenario, "--out", cli_csv], 300, env=self.env)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = run([PYTHON, replay, "-s", scenario, "-o", grc_csv], 300, env=self.env, cwd=self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        cli_bytes, grc_bytes = read_bytes(cli_csv), read_bytes(grc_csv)
        rows = cli_bytes.count(b"\n") - 1
        self.assertGreater(rows, 50, "the CLI track is nearly empty")   # 4 s at 0.05 s hops
        self.assertEqual(grc_bytes, cli_bytes)

    # (c)
    def test_simulation_gui_runs_offscreen(self):
        gui = self.script("bistatic_simulation_gui")
        driver = os.path.join(self.tmp, "drive_gui.py")
        with open(driver, "w") as f:
            f.write(GUI_DRIVER)
        p = run([PYTHON, driver, gui, "bistatic_simulation_gui", "8", "60"], 120, env=self.env,
                cwd=self.tmp)
        self.assertEqual(p.returncode, 0, p.stdout[-2000:] + p.stderr[-4000:])
        self.assertNotIn("Traceback", p.stderr)
        stats = json.loads(p.stdout.strip().splitlines()[-1])
        print("simulation GUI:", stats, file=sys.stderr)
        self.assertEqual(stats["receivers"], ["rx1", "rx2"])
        self.assertGreater(stats["detections"], 40)      # both detectors reached the plot
        self.assertGreater(stats["rows"], 0, stats)      # and the online tracker's rows too
        self.assertGreater(stats["redraws"], 0)
        self.assertEqual(stats["bad"], 0)
        # known start, fusion: the first seconds of track stay on the preset's path
        self.assertLess(stats["max_error_m"], 3.0, stats)

    # (d)
    def test_live_without_device_fails_naming_the_args(self):
        live = self.script("bistatic_live_usrp")
        args = "type=x300,addr=127.0.0.1"      # loopback: nothing answers, nothing is broadcast
        p = run([PYTHON, live, "--rx1-args", args, "--rx2-args", args,
                 "-o", os.path.join(self.tmp, "live.csv")], 30, env=self.env, cwd=self.tmp)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("127.0.0.1", p.stderr)
        self.assertIn("no USRP answered", p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "live.csv")))


if __name__ == "__main__":
    unittest.main()
