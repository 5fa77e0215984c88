#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The GRC flowgraphs of grc/: every one compiles with grcc; the compiled replay gives the CLI's
track byte for byte, replays 3 receivers, passes its Method through; a bad parameter value of a
generated script (replay, GUI) is one line and exit 1; the simulation GUI runs offscreen with the
blocks' default settings and its track follows the truth (tests/bench/simulation_gui.py measures
whether it holds real time); the live USRP graph without a device fails fast with a one-line
error naming the device args, and takes its clock and time source as parameters (default
gpsdo)."""

import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

SOURCE = os.environ.get("BISTATIC_SOURCE_DIR",
                        os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GRC_DIR = os.path.join(SOURCE, "grc")
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
CLI = [PYTHON, "-m", "gnuradio.bistatic.cli"]

# three receivers around the drone, two elements each (the replay graph has no fixed count)
SCENE3 = """receivers:
  - {name: rx1, position_m: [0.0, 0.0], illuminator_m: [-140.0, 145.0], carrier_hz: 1.85e9,
     array: {num_elements: 2, spacing_m: 0.081, axis_deg: 0.0}}
  - {name: rx2, position_m: [40.0, 0.0], illuminator_m: [230.0, -100.0], carrier_hz: 1.87e9,
     array: {num_elements: 2, spacing_m: 0.081, axis_deg: 10.0}}
  - {name: rx3, position_m: [20.0, -30.0], illuminator_m: [190.0, 160.0], carrier_hz: 1.86e9,
     array: {num_elements: 2, spacing_m: 0.081, axis_deg: 5.0}}
"""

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
# the graph's canceller and detector settings against the blocks' own defaults
from gnuradio import bistatic
fs, m = tb.samp_rate, tb.elements
settings = {}
for name, default, getters in (
        ("detector", bistatic.caf_detector(fs, m), ("gamma", "min_doppler_hz", "window_s",
         "hop_s", "max_doppler_hz", "delay_bins", "cfar_cells", "guard_cells", "censor_cells")),
        ("canceller", bistatic.multicit_canceller(fs, m), ("taps", "cit_s", "lead_taps",
         "doppler_taps", "estimation_decimation", "regularization"))):
    for k in (0, 1):
        block = getattr(tb, f"{name}_{k}")
        for g in getters:
            if getattr(block, g)() != getattr(default, g)():
                settings[f"{name}_{k}.{g}"] = [getattr(block, g)(), getattr(default, g)()]
t, xy = snap["track_t"], snap["track_xy"]
truth = scene.preset_trajectory(tb.preset)
err = float(np.max(np.linalg.norm(xy - truth.position(t), axis=1))) if len(t) else math.nan
print(json.dumps({"elapsed_s": time.monotonic() - t0, "rows": tb.track_plot.rows_received,
                  "detections": tb.track_plot.detections_received,
                  "redraws": tb.track_plot.redraws, "bad": tb.track_plot.data.num_bad,
                  "track_s": float(t[-1] - t[0]) if len(t) else 0.0, "max_error_m": err,
                  "receivers": snap["names"], "not_default": settings}))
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

    def simulated(self, name, *args):
        """The scenario.yml of `gr-bistatic simulate ARGS` in tmp/NAME (simulated once)."""
        sim = os.path.join(self.tmp, name)
        scenario = os.path.join(sim, "scenario.yml")
        if not os.path.exists(scenario):
            p = run(CLI + ["simulate", *args, "--out", sim], 300, env=self.env)
            self.assertEqual(p.returncode, 0, p.stderr)
        return scenario

    def two_receivers(self):
        return self.simulated("sim", "--preset", "triangle", "--duration", "4", "--elements", "2")

    def three_receivers(self):
        scene = os.path.join(self.tmp, "scene3.yml")
        with open(scene, "w") as f:
            f.write(SCENE3)
        return self.simulated("sim3", "--scene", scene, "--duration", "3")

    def replay(self, scenario, method, csv):
        return run([PYTHON, self.script("bistatic_replay"), "-s", scenario, "-m", method,
                    "-o", csv], 180, env=self.env, cwd=self.tmp)

    # (b)
    def test_replay_equals_cli_track(self):
        scenario = self.two_receivers()
        cli_csv, grc_csv = os.path.join(self.tmp, "cli.csv"), os.path.join(self.tmp, "grc.csv")
        p = run(CLI + ["track", scenario, "--out", cli_csv], 300, env=self.env)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = run([PYTHON, self.script("bistatic_replay"), "-s", scenario, "-o", grc_csv], 300,
                env=self.env, cwd=self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        cli_bytes, grc_bytes = read_bytes(cli_csv), read_bytes(grc_csv)
        rows = cli_bytes.count(b"\n") - 1
        self.assertGreater(rows, 50, "the CLI track is nearly empty")   # 4 s at 0.05 s hops
        self.assertEqual(grc_bytes, cli_bytes)

    def test_replay_any_receivers_and_its_method(self):
        """2 and 3 receivers: -m paper and -m fusion both follow the truth, differently (the
        Method parameter reaches the tracker); -m nonsense is refused naming the methods."""
        for name, scenario in (("2 rx", self.two_receivers()), ("3 rx", self.three_receivers())):
            n_rx = 2 if name == "2 rx" else 3
            truth = os.path.join(os.path.dirname(scenario), "truth.csv")
            tracks = {}
            for method in ("paper", "fusion"):
                with self.subTest(receivers=name, method=method):
                    csv = os.path.join(self.tmp, f"{n_rx}rx_{method}.csv")
                    p = self.replay(scenario, method, csv)      # hangs before the fix: timeout
                    self.assertEqual(p.returncode, 0, p.stderr[-3000:])
                    with open(csv) as f:
                        header = f.readline().strip().split(",")
                    self.assertEqual([c for c in header if c.startswith("doppler_")],
                                     [f"doppler_rx{k + 1}_hz" for k in range(n_rx)])
                    p = run(CLI + ["evaluate", "--track", csv, "--truth", truth], 60,
                            env=self.env)
                    self.assertEqual(p.returncode, 0, p.stderr)
                    stats = dict(re.findall(r"(\w+)=([\d.]+)", p.stdout))
                    self.assertGreater(int(stats["rows"]), 40, p.stdout)      # 3 s, 0.05 s hops
                    self.assertLess(float(stats["p90"]), 0.5, p.stdout)
                    tracks[method] = read_bytes(csv)
            self.assertNotEqual(tracks["paper"], tracks["fusion"], name)
        p = self.replay(scenario, "nonsense", os.path.join(self.tmp, "nonsense.csv"))
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("method must be one of", p.stderr)
        self.assertIn("'nonsense'", p.stderr)
        self.assertOneLine(p, "bistatic_replay")

    def assertOneLine(self, p, prog):
        """A failed generated script: exit 1, stderr one line `PROG: error: ...`."""
        self.assertEqual(p.returncode, 1, p.stderr[-3000:])
        lines = p.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, p.stderr[-3000:])
        self.assertTrue(lines[0].startswith(f"{prog}: error: "), lines[0])

    def test_bad_parameter_is_one_line(self):
        """Any bad value of a generated script's parameter (argparse cannot check them: GRC
        gives it only a type) is one line naming it and exit 1, never the constructor's
        traceback."""
        scenario = self.two_receivers()
        csv = os.path.join(self.tmp, "bad.csv")
        replay = [PYTHON, self.script("bistatic_replay")]
        gui = [PYTHON, self.script("bistatic_simulation_gui")]
        for args, prog, words in (
                (replay + ["-s", "missing.yml", "-o", csv], "bistatic_replay",
                 ("missing.yml", "not found")),
                (replay + ["-s", scenario, "--start-from", "nonsense", "-o", csv],
                 "bistatic_replay", ("start_from='nonsense'", "scenario or aoa")),
                (gui + ["-p", "nonsense"], "bistatic_simulation_gui", ("'nonsense'", "u-shape")),
                (gui + ["-s", "-5"], "bistatic_simulation_gui", ("sample_rate_hz", "-5"))):
            with self.subTest(args=args[2:]):
                p = run(args, 120, env=self.env, cwd=self.tmp)
                self.assertOneLine(p, prog)
                for w in words:
                    self.assertIn(w, p.stderr)
                self.assertFalse(os.path.exists(csv))

    def test_replay_graph_has_no_hop_literal(self):
        """The tracker's grid step comes from the detectors (no '0.05' to keep in agreement): the
        tracker takes the resolved configuration and hop_s None."""
        with open(os.path.join(GRC_DIR, "bistatic_replay.grc")) as f:
            grc = f.read()
        self.assertNotIn("0.05", grc)
        with open(self.script("bistatic_replay")) as f:
            script = f.read()
        # the tracker and sink take the configuration resolved from the scenario (its hop is
        # the detectors')
        self.assertIn("bistatic.resolve_config(scenario", script)
        self.assertRegex(script, r"bistatic\.tracker\(config, [^\n]*, None, True\)")

    def test_own_flowgraph_example(self):
        """docs/flowgraphs.md's example (examples/own_flowgraph.py: file_source -> deinterleave ->
        canceller -> detector -> tracker -> track_sink, tb.run()) run as a user runs it, from
        another folder with relative paths: its track follows the truth."""
        sim = os.path.dirname(self.simulated("sim_cf32", "--preset", "triangle", "--duration",
                                             "4", "--elements", "2", "--datatype", "cf32_le"))
        example = os.path.join(SOURCE, "examples", "own_flowgraph.py")
        with open(os.path.join(SOURCE, "docs", "flowgraphs.md")) as f:
            doc = f.read()
        with open(example) as f:
            code = f.read()
        block = doc.split("```python\n", 1)[1].split("```", 1)[0]
        for line in block.splitlines():           # the page shows the example's code
            self.assertIn(line.strip(), code)
        p = run([PYTHON, example, os.path.join("sim_cf32", "scenario.yml"), "own.csv"], 300,
                env=self.env, cwd=self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        p = run(CLI + ["evaluate", "--track", "own.csv", "--truth",
                       os.path.join("sim_cf32", "truth.csv")], 60, env=self.env, cwd=self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        stats = dict(re.findall(r"(\w+)=([\d.]+)", p.stdout))
        self.assertGreater(int(stats["rows"]), 60, p.stdout)        # 4 s at 0.05 s hops
        self.assertLess(float(stats["p90"]), 0.5, p.stdout)
        self.assertTrue(os.path.isdir(sim))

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
        self.assertEqual(stats["not_default"], {})     # T_c, gamma, notch as docs/ give them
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

    def test_live_clock_and_time_source_are_parameters(self):
        """docs/live.md: gpsdo on both nodes; the graph defaults to it and passes -c/-t on."""
        live = self.script("bistatic_live_usrp")
        with open(live) as f:
            code = f.read()
        self.assertIn("clock_source='gpsdo', time_source='gpsdo'", code)
        self.assertEqual(code.count("clock_source=clock_source, time_source=time_source"), 2)
        args = "type=x300,addr=127.0.0.1"
        for flag, value, name in (("--clock-source", "nonsense", "clock_source"),
                                  ("--time-source", "gps", "time_source")):
            with self.subTest(flag=flag):
                p = run([PYTHON, live, "--rx1-args", args, "--rx2-args", args, flag, value,
                         "-o", os.path.join(self.tmp, "live.csv")], 30, env=self.env,
                        cwd=self.tmp)
                self.assertNotEqual(p.returncode, 0)
                self.assertIn(f"{name}={value!r}: must be one of", p.stderr)
                self.assertNotIn("Traceback", p.stderr)


if __name__ == "__main__":
    unittest.main()
