#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Known-answer tests of evaluate.py and report.py on synthetic CSVs."""

import logging
import os
import shutil
import tempfile
import unittest

import numpy as np

from gnuradio.bistatic import evaluate as ev
from gnuradio.bistatic import report

RECEIVERS = [
    {"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0],
     "carrier_hz": 1.85e9, "num_elements": 4, "array": {"spacing_m": 0.081, "axis_deg": 0.0}},
    {"name": "rx2", "position_m": [40.0, 0.0], "illuminator_m": [230.0, 90.0],
     "carrier_hz": 1.87e9, "num_elements": 4, "array": {"spacing_m": 0.081, "axis_deg": 0.0}},
]


def u_shape(t):
    """A U: down the left leg, a half circle, up the right leg (about 2 m/s)."""
    t = np.asarray(t, float)
    x = np.empty_like(t)
    y = np.empty_like(t)
    leg, r = 10.0, 5.0
    s = 2.0 * t  # arc length
    a = s < leg
    x[a], y[a] = -r, 30.0 - s[a]
    b = (s >= leg) & (s < leg + np.pi * r)
    th = np.pi + (s[b] - leg) / r
    x[b], y[b] = r * np.cos(th), 20.0 + r * np.sin(th)
    c = s >= leg + np.pi * r
    x[c], y[c] = r, 20.0 + (s[c] - leg - np.pi * r)
    return x, y


def triangle(t):
    pts = np.array([[-6.0, 18.0], [6.0, 18.0], [0.0, 28.0], [-6.0, 18.0]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.clip(2.0 * np.asarray(t, float), 0, cum[-1])
    return np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])


def write_truth(path, traj=u_shape, duration_s=20.0):
    t = np.round(np.arange(0.0, duration_s + 1e-9, 0.01), 6)
    x, y = traj(t)
    with open(path, "w") as f:
        f.write("time_s,x_m,y_m\n")
        for row in zip(t, x, y):
            f.write("%.3f,%.6f,%.6f\n" % row)
    return t, x, y


def write_track(path, t, x, y, doppler=None, flags=None, extra_header=""):
    """Track CSV in the track sink's format; doppler = {rx: array}."""
    doppler = doppler or {}
    cols = ["time_s", "x_m", "y_m", "vx_mps", "vy_mps"] + \
        [f"doppler_{rx}_hz" for rx in doppler] + ["flags"]
    if extra_header:
        cols.insert(3, extra_header)
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(len(t)):
            vals = ["%.4f" % t[i], "%.6f" % x[i], "%.6f" % y[i]]
            if extra_header:
                vals.append("7")
            vals += ["0.0", "0.0"] + ["%.3f" % doppler[rx][i] for rx in doppler]
            vals.append('"%s"' % (flags[i] if flags else ""))
            f.write(",".join(vals) + "\n")


class EvaluateKnownAnswers(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qa_evaluate_")
        self.truth = os.path.join(self.dir, "truth.csv")
        write_truth(self.truth)

    def tearDown(self):
        shutil.rmtree(self.dir)

    def p(self, name):
        return os.path.join(self.dir, name)

    def test_constant_offset(self):
        # Track = truth + 0.3 m along x at hop times between the truth samples:
        # interpolation of the (piecewise linear) truth is exact on the legs.
        t = np.arange(0.0, 4.9, 0.05) + 0.025  # first leg only: a straight line
        x, y = u_shape(t)
        write_track(self.p("track.csv"), t, x + 0.3, y)
        r = ev.evaluate(self.p("track.csv"), self.truth)
        self.assertEqual(r["count"], t.size)
        for k in ("p50_m", "p90_m", "max_m", "rmse_m"):
            self.assertAlmostEqual(r[k], 0.3, places=5, msg=k)
        self.assertEqual(r["skipped"], 0)

    def test_known_distribution(self):
        # Errors 0.01 .. 1.00 m in 100 rows, in random order, random directions.
        rng = np.random.default_rng(1)
        t = np.linspace(0.5, 19.5, 100)
        x, y = u_shape(t)
        e = rng.permutation(np.arange(1, 101) / 100.0)
        a = rng.uniform(0, 2 * np.pi, 100)
        write_track(self.p("track.csv"), t, x + e * np.cos(a), y + e * np.sin(a))
        r = ev.evaluate(self.p("track.csv"), self.truth)
        # The truth is sampled every 10 ms on a curve: interpolation costs < 1 mm.
        self.assertAlmostEqual(r["p50_m"], np.percentile(e, 50), delta=2e-3)
        self.assertAlmostEqual(r["p90_m"], np.percentile(e, 90), delta=2e-3)
        self.assertAlmostEqual(r["max_m"], 1.0, delta=2e-3)
        self.assertAlmostEqual(r["rmse_m"], np.sqrt(np.mean(e ** 2)), delta=2e-3)

    def test_rows_outside_truth_span_are_skipped(self):
        t = np.arange(-1.0, 22.0, 0.05)
        x, y = u_shape(np.clip(t, 0, 20))
        write_track(self.p("track.csv"), t, x, y)
        r = ev.evaluate(self.p("track.csv"), self.truth)
        inside = np.count_nonzero((t >= 0) & (t <= 20.0 + 1e-6))
        self.assertEqual(r["count"], inside)
        self.assertEqual(r["skipped"], t.size - inside)
        self.assertLess(r["max_m"], 1e-4)

    def test_liberal_reader(self):
        t = np.arange(0.0, 4.0, 0.05)
        x, y = u_shape(t)
        d = {"rx1": np.linspace(-5, 5, t.size), "rx2": np.full(t.size, 3.0)}
        flags = ["gap,extrapolated" if i % 7 == 0 else "" for i in range(t.size)]
        write_track(self.p("track.csv"), t, x, y + 0.1, d, flags, extra_header="mystery")
        with self.assertLogs("gnuradio.bistatic.evaluate", level=logging.WARNING) as cm:
            tr = ev.read_track(self.p("track.csv"))
        self.assertIn("mystery", cm.output[0])
        self.assertEqual(sorted(tr["doppler_hz"]), ["rx1", "rx2"])
        np.testing.assert_allclose(tr["doppler_hz"]["rx1"], d["rx1"], atol=1e-3)
        self.assertEqual(tr["flags"][0], "gap,extrapolated")
        r = ev.evaluate(self.p("track.csv"), self.truth)
        self.assertAlmostEqual(r["p90_m"], 0.1, places=5)

    def assertOneLineError(self, track, truth, *words):
        with self.assertRaises(ev.EvaluationError) as cm:
            ev.evaluate(track, truth)
        msg = str(cm.exception)
        self.assertNotIn("\n", msg)
        for w in words:
            self.assertIn(w, msg)
        return msg

    def test_bad_inputs(self):
        t = np.arange(0.0, 4.0, 0.05)
        x, y = u_shape(t)
        good = self.p("good.csv")
        write_track(good, t, x, y)
        self.assertOneLineError(self.p("nope.csv"), self.truth, "nope.csv", "not found")
        self.assertOneLineError(good, self.p("nope.csv"), "nope.csv", "not found")
        open(self.p("empty.csv"), "w").close()
        self.assertOneLineError(self.p("empty.csv"), self.truth, "empty.csv", "empty")
        with open(self.p("header.csv"), "w") as f:
            f.write("time_s,x_m,y_m\n")
        self.assertOneLineError(self.p("header.csv"), self.truth, "header.csv", "no rows")
        with open(self.p("nan.csv"), "w") as f:
            f.write("time_s,x_m,y_m,flags\n0.0,1,2,\n0.05,nan,2,\n")
        self.assertOneLineError(self.p("nan.csv"), self.truth, "nan.csv", "line 3", "x_m")
        with open(self.p("back.csv"), "w") as f:
            f.write("time_s,x_m,y_m\n0.0,1,2\n0.10,1,2\n0.05,1,2\n")
        self.assertOneLineError(self.p("back.csv"), self.truth, "back.csv", "backwards")
        with open(self.p("cols.csv"), "w") as f:
            f.write("time_s,x_m,vx_mps\n0.0,1,2\n")
        self.assertOneLineError(self.p("cols.csv"), self.truth, "cols.csv", "y_m")
        with open(self.p("text.csv"), "w") as f:
            f.write("time_s,x_m,y_m\n0.0,1,abc\n")
        self.assertOneLineError(self.p("text.csv"), self.truth, "text.csv", "abc")
        with open(self.p("ragged.csv"), "w") as f:
            f.write("time_s,x_m,y_m\n0.0,1\n")
        self.assertOneLineError(self.p("ragged.csv"), self.truth, "ragged.csv", "fields")
        write_track(self.p("late.csv"), t + 100.0, x, y)
        self.assertOneLineError(self.p("late.csv"), self.truth, "late.csv", "span")
        with open(self.p("truth_dup.csv"), "w") as f:
            f.write("time_s,x_m,y_m\n0.0,1,2\n0.0,1,2\n")
        self.assertOneLineError(good, self.p("truth_dup.csv"), "truth_dup.csv", "increase")
        self.assertOneLineError(good, self.dir, self.dir, "directory")


def write_raster(path, truth_t, receiver, num_bins, hop_s, window_s, duration_s):
    """A float32 raster with a peak at the truth Doppler over a noise floor."""
    rng = np.random.default_rng(3)
    f = (np.arange(num_bins) - num_bins // 2) / window_s
    rows = int((duration_s - window_s) / hop_s) + 1
    tc = np.arange(rows) * hop_s + window_s / 2
    fd = np.interp(tc, *truth_t)
    img = rng.normal(-30.0, 2.0, (rows, num_bins))
    img += 28.0 * np.exp(-0.5 * ((f[None, :] - fd[:, None]) / 1.5) ** 2)
    img[:, num_bins // 2] = 0.0  # residual zero-Doppler clutter
    img.astype(np.float32).tofile(path)
    return rows


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qa_report_")

    def tearDown(self):
        if os.environ.get("QA_REPORT_KEEP"):
            print("report kept in", self.dir)
        else:
            shutil.rmtree(self.dir)

    def test_report_figures_and_table(self):
        rng = np.random.default_rng(2)
        cases = []
        for name, traj in (("u-shape", u_shape), ("triangle", triangle)):
            truth = os.path.join(self.dir, f"truth_{name}.csv")
            tt, tx, ty = write_truth(truth, traj)
            tdop = report._truth_doppler({"time_s": tt, "x_m": tx, "y_m": ty}, RECEIVERS)
            t = np.arange(0.25, 19.8, 0.05)
            x, y = traj(t)
            dop = {rx: np.interp(t, *tdop[rx]) for rx in ("rx1", "rx2")}
            specs = {
                "paper": (0.25, 0.0, None),
                "paper-aoa-start": (0.15, 0.9, None),
                "baseline": (0.25, 0.0, "jumps"),
                "aoa": (0.8, 0.0, None),
                "fusion": (0.1, 0.0, None),
            }
            for method, (sigma, bias, kind) in specs.items():
                px = x + rng.normal(0, sigma, t.size) + bias
                py = y + rng.normal(0, sigma, t.size)
                d = {rx: v + rng.normal(0, 0.5, t.size) for rx, v in dop.items()}
                if kind == "jumps":
                    for rx in d:
                        j = rng.random(t.size) < 0.08
                        d[rx][j] += rng.choice([-1, 1], j.sum()) * rng.uniform(10, 30, j.sum())
                    px = px + np.cumsum(rng.normal(0, 0.05, t.size))
                path = os.path.join(self.dir, f"{name}_{method}.csv")
                write_track(path, t, px, py, d)
                cases.append({"trajectory": name, "method": method, "track_csv": path,
                              "truth_csv": truth})
            if name == "u-shape":
                rasters = []
                for rx in ("rx1", "rx2"):
                    rp = os.path.join(self.dir, f"raster_{rx}.f32")
                    rows = write_raster(rp, tdop[rx], rx, 101, 0.05, 0.5, 20.0)
                    self.assertGreater(rows, 300)
                    rasters.append({"receiver": rx, "path": rp, "num_bins": 101,
                                    "hop_s": 0.05, "window_s": 0.5, "trajectory": name,
                                    "max_doppler_hz": 60.0})
        out = os.path.join(self.dir, "report")
        res = report.write_report(out, cases, spectrograms=rasters,
                                  doppler={"receivers": RECEIVERS}, details=True)
        names = sorted(os.path.basename(p) for p in res["figures"])
        self.assertEqual(names, sorted([
            "trajectory_u-shape.png", "trajectory_triangle.png", "cdf_u-shape.png",
            "cdf_triangle.png", "doppler_u-shape.png", "doppler_triangle.png",
            "spectrogram_rx1_u-shape.png", "spectrogram_rx2_u-shape.png"]))
        for p in res["figures"]:
            with open(p, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
            self.assertGreater(os.path.getsize(p), 10000)
        with open(res["markdown"]) as f:
            md = f.read()
        self.assertIn("1.1 m (1.2 m in the intro)", md)
        self.assertIn("| 1.3 m", md)
        # Each case's own p90 is in the table.
        for c in res["cases"]:
            self.assertIn("%.2f" % c["result"]["p90_m"], md)
            self.assertIn(f"({os.path.basename(res['figures'][0])})", md)
        paper_u = next(c for c in res["cases"]
                       if c["method"] == "paper" and c["trajectory"] == "u-shape")
        # sigma 0.25 m per axis: Rayleigh p90 = 0.25 * sqrt(2 ln 10) = 0.54 m.
        self.assertAlmostEqual(paper_u["result"]["p90_m"], 0.536, delta=0.06)

    def test_truth_doppler_sign(self):
        # Target moving straight at a receiver, the illuminator beyond the
        # receiver on the same line: both paths shorten at 3 m/s, f = +6 / lambda.
        rx = [{"name": "r", "position_m": [0.0, 0.0], "illuminator_m": [0.0, -200.0],
               "carrier_hz": 1.85e9}]
        t = np.arange(0, 2, 0.01)
        tr = {"time_s": t, "x_m": np.zeros_like(t), "y_m": 30.0 - 3.0 * t}
        _, f = report._truth_doppler(tr, rx)["r"]
        lam = 299792458.0 / 1.85e9
        np.testing.assert_allclose(f, 6.0 / lam, rtol=1e-6)
        tr["y_m"] = 30.0 + 3.0 * t  # now moving away: both paths grow
        _, f = report._truth_doppler(tr, rx)["r"]
        np.testing.assert_allclose(f, -6.0 / lam, rtol=1e-4)

    def test_bad_raster(self):
        with self.assertRaises(report.ReportError) as cm:
            report.read_raster(os.path.join(self.dir, "none.f32"), 101)
        self.assertIn("none.f32", str(cm.exception))
        p = os.path.join(self.dir, "short.f32")
        np.zeros(50, np.float32).tofile(p)
        with self.assertRaises(report.ReportError):
            report.read_raster(p, 101)

    def test_aliases_and_incomplete_spectrogram(self):
        truth = os.path.join(self.dir, "truth.csv")
        write_truth(truth)
        t = np.arange(0.25, 19.8, 0.05)
        x, y = u_shape(t)
        track = os.path.join(self.dir, "t.csv")
        write_track(track, t, x + 0.2, y)
        with self.assertLogs("gnuradio.bistatic.report", "WARNING"):
            path = report.write_report(
                os.path.join(self.dir, "r"),
                [{"trajectory": "u-shape", "method": "paper-aoa", "track_csv": track,
                  "truth_csv": truth}],
                spectrograms=[{"raster_dir": self.dir, "trajectory": "u-shape"}])
        with open(path) as f:
            md = f.read()
        self.assertIn("| Proposed, start from AoA | 0.20 m | 1.1 m", md)
        self.assertIn("spectrogram skipped", md)

    def test_truth_doppler_at_the_array_centre(self):
        """The report's truth Doppler belongs where the tracker models the measurement: the
        centre of a 4-element ULA (here 0.5 m apart along y, so the centre is 0.75 m up), not
        element 0. Truth: straight at 2 m/s along x at y = 30 m."""
        from gnuradio.bistatic import geometry
        t = np.arange(0.0, 5.0, 0.01)
        truth = {"time_s": t, "x_m": 5.0 + 2.0 * t, "y_m": np.full_like(t, 30.0)}
        r = {"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0],
             "carrier_hz": 1.85e9, "num_elements": 4, "array": {"spacing_m": 0.5, "axis_deg": 90.0}}
        f = report._truth_doppler(truth, [r])["rx1"][1]
        p = np.column_stack([truth["x_m"], truth["y_m"]])
        lam = geometry.SPEED_OF_LIGHT_MPS / 1.85e9
        centre = geometry.bistatic_doppler_hz(p, [2.0, 0.0], [-140.0, 145.0], [0.0, 0.75], lam)
        element0 = geometry.bistatic_doppler_hz(p, [2.0, 0.0], [-140.0, 145.0], [0.0, 0.0], lam)
        np.testing.assert_allclose(f[1:-1], centre[1:-1], atol=1e-4)
        self.assertGreater(np.max(np.abs(centre - element0)), 0.01)

    def test_no_cases(self):
        with self.assertRaises(report.ReportError):
            report.write_report(self.dir, [])


if __name__ == "__main__":
    unittest.main()
