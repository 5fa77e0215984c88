#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Scenario file: round trip, liberal reading, one-line errors naming the file."""

import os
import shutil
import tempfile
import warnings

import numpy as np
from gnuradio import gr_unittest

from gnuradio.bistatic.scenario import ScenarioError, read_scenario, write_scenario
from gnuradio.bistatic.sigmf_io import RecordingError, SigmfWriter


class qa_scenario(gr_unittest.TestCase):

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qa_scenario_")
        os.makedirs(os.path.join(self.dir, "rec"))
        self.rec("rx1", 5, 2.5e6, 1.85e9)
        self.rec("rx2", 5, 2.5e6, 1.87e9)

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def rec(self, name, channels, fs, fc):
        w = SigmfWriter(os.path.join(self.dir, "rec", name), fs, fc, channels, "cf32_le")
        w.write(np.zeros((channels, 100), np.complex64))
        w.close()

    def yml(self, text, name="s.yml"):
        p = os.path.join(self.dir, name)
        with open(p, "w") as f:
            f.write(text)
        return p

    RX = """receivers:
  - name: rx1
    recording: rec/rx1.sigmf-meta
    position_m: [0.0, 0.0]
    illuminator_m: [-140.0, 145.0]
    array: {spacing_m: 0.081, axis_deg: 0.0}
  - name: rx2
    recording: rec/rx2.sigmf-meta
    position_m: [40.0, 0.0]
    illuminator_m: [190.0, 160.0]
    array: {spacing_m: 0.080, axis_deg: 10.0}
"""

    def test_round_trip(self):
        rxs = [{"name": "rx1", "recording": os.path.join(self.dir, "rec", "rx1.sigmf-meta"),
                "position_m": [0, 0], "illuminator_m": [-140, 145],
                "array": {"spacing_m": 0.081, "axis_deg": 0.0}},
               {"name": "rx2", "recording": os.path.join(self.dir, "rec", "rx2.sigmf-meta"),
                "position_m": [40, 0], "illuminator_m": [190, 160],
                "array": {"spacing_m": 0.08, "axis_deg": 10.0}}]
        p = write_scenario(os.path.join(self.dir, "out.yml"), rxs, [-5.0, 44.0], {"cit_s": 0.1})
        with open(p) as f:
            text = f.read()
        self.assertIn("recording: rec/rx1.sigmf-meta", text)  # written relative
        sc = read_scenario(p)
        self.assertEqual(sc.initial_position_m, [-5.0, 44.0])
        self.assertEqual(sc.processing, {"cit_s": 0.1})
        self.assertEqual(sc.sample_rate_hz, 2.5e6)
        self.assertEqual(sc.receivers, [
            {"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0],
             "carrier_hz": 1.85e9, "num_elements": 4, "array": {"spacing_m": 0.081, "axis_deg": 0.0}},
            {"name": "rx2", "position_m": [40.0, 0.0], "illuminator_m": [190.0, 160.0],
             "carrier_hz": 1.87e9, "num_elements": 4, "array": {"spacing_m": 0.08, "axis_deg": 10.0}}])
        self.assertEqual(sc.recordings[0], os.path.join(self.dir, "rec", "rx1.sigmf-meta"))

    def test_resolved_configuration(self):
        """config.resolve: the detector's own grid (hop, window, bins from the override), the
        array centre, the overrides per block with unknown keys dropped; the tracker and the
        track sink built from it without the scenario file (it is deleted first)."""
        from gnuradio.bistatic.config import resolve
        from gnuradio.bistatic.track_sink import track_sink
        from gnuradio.bistatic.tracking.blocks import tracker
        p = self.yml(self.RX + "target: {initial_position_m: [-5.0, 44.0]}\n"
                     "processing:\n  caf_detector: {window_s: 0.4, hop_s: 0.04, max_doppler_hz: 100.0}\n"
                     "  multicit_canceller: {cit_s: 0.5}\n"
                     "  tracker: {gate_hz: 6.0, colour: 1}\n")
        with self.assertLogs("gr-bistatic.config", "WARNING"):
            cfg = resolve(p)
        self.assertEqual(cfg.canceller_cit_s, 0.5)
        self.assertEqual((cfg.detector.hop_s, cfg.detector.window_s, cfg.detector.doppler_bins,
                          cfg.detector.max_doppler_hz), (0.04, 0.4, 2 * 40 + 1, 100.0))
        self.assertEqual(cfg.names, ["rx1", "rx2"])
        self.assertEqual(cfg.overrides["tracker"], {"gate_hz": 6.0})
        self.assertEqual(cfg.initial_position_m, [-5.0, 44.0])
        # 4 elements 0.081 m apart along the x axis: the centre 1.5 spacings from element 0
        np.testing.assert_allclose(cfg.receivers[0].array_centre_m, [1.5 * 0.081, 0.0], atol=1e-12)
        c = np.array([40.0, 0.0]) + 1.5 * 0.08 * np.array([np.cos(np.radians(10)), np.sin(np.radians(10))])
        np.testing.assert_allclose(cfg.receivers[1].array_centre_m, c, atol=1e-12)
        shutil.rmtree(os.path.join(self.dir, "rec"))
        os.remove(p)
        trk = tracker(cfg, "paper", "scenario")
        self.assertEqual(trk.engine.hop_s, 0.04)
        # the fusion's notch model takes the canceller's sub-CIT from the scenario
        self.assertEqual(trk.engine.ekf_args["canceller_cit_s"], 0.5)
        np.testing.assert_allclose(trk.engine.p_init, [-5.0, 44.0])
        self.assertEqual(trk.engine.fillers[0].gate_hz, 6.0)
        np.testing.assert_allclose(trk.engine.links[1].doppler_rx, c, atol=1e-12)
        snk = track_sink("", cfg)
        self.assertIsNone(snk.writer)

    def test_initial_position_sigma(self):
        """target.initial_position_sigma_m: a few cm by default, read into the resolved
        configuration and the tracker's known start; a non-positive one is refused."""
        from gnuradio.bistatic.config import resolve
        from gnuradio.bistatic.tracking.blocks import tracker
        p = self.yml(self.RX + "target: {initial_position_m: [-5.0, 44.0]}\n")
        self.assertEqual(read_scenario(p).initial_position_sigma_m, 0.05)
        p = self.yml(self.RX + "target: {initial_position_m: [-5.0, 44.0], "
                               "initial_position_sigma_m: 0.3}\n")
        cfg = resolve(p)
        self.assertEqual(cfg.initial_position_sigma_m, 0.3)
        self.assertEqual(tracker(cfg, "fusion", "scenario").engine.initial_position_sigma_m, 0.3)
        p = self.yml(self.RX + "target: {initial_position_m: [-5.0, 44.0], "
                               "initial_position_sigma_m: -1}\n")
        with self.assertRaisesRegex(ScenarioError, "initial_position_sigma_m"):
            read_scenario(p)

    def test_liberal_read(self):
        p = self.yml(self.RX.replace("    array: {spacing_m: 0.081, axis_deg: 0.0}\n",
                                     "    array: {spacing_m: 0.081, axis_deg: 0.0}\n    colour: red\n")
                     + "extra: 1\n")
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            sc = read_scenario(p)
        msgs = [str(i.message) for i in w]
        self.assertTrue(any("colour" in m and p in m for m in msgs), msgs)
        self.assertTrue(any("extra" in m for m in msgs), msgs)
        self.assertIsNone(sc.initial_position_m)  # no target section
        self.assertEqual(sc.processing, {})       # no processing section
        # relative to the YAML's folder, not to the working directory
        cwd = os.getcwd()
        try:
            os.chdir("/")
            self.assertEqual(len(read_scenario(p).receivers), 2)
        finally:
            os.chdir(cwd)

    def assertOneLine(self, exc, text, *fragments):
        with self.assertRaises(exc) as cm:
            read_scenario(self.yml(text) if text is not None else os.path.join(self.dir, "none.yml"))
        msg = str(cm.exception)
        self.assertNotIn("\n", msg)
        for f in fragments:
            self.assertIn(f, msg)
        self.assertTrue(isinstance(cm.exception, ValueError))
        return msg

    def test_errors(self):
        self.assertOneLine(ScenarioError, None, "none.yml", "not found")
        self.assertOneLine(ScenarioError, "receivers: [\n", "s.yml", "YAML")
        self.assertOneLine(ScenarioError, "target: {}\n", "s.yml", "no receivers")
        one = self.RX.split("  - name: rx2")[0]
        self.assertOneLine(ScenarioError, one, "s.yml", "one receiver")
        self.assertOneLine(RecordingError, self.RX.replace("rec/rx2", "rec/rx9"), "rx9.sigmf-meta",
                           "not found")
        self.assertOneLine(ScenarioError, self.RX.replace("position_m: [40.0, 0.0]", "position_m: [40.0]"),
                           "s.yml", "position_m")
        # channel count vs array
        self.assertOneLine(ScenarioError, self.RX.replace("{spacing_m: 0.081, axis_deg: 0.0}",
                                                          "{spacing_m: 0.081, axis_deg: 0.0, num_elements: 2}"),
                           "s.yml", "2 elements", "4 surveillance channels")
        self.assertOneLine(ScenarioError, self.RX.replace("    array: {spacing_m: 0.081, axis_deg: 0.0}\n", ""),
                           "s.yml", "no array")
        # different sample rates
        self.rec("rx3", 5, 1.92e6, 1.87e9)
        self.assertOneLine(ScenarioError, self.RX.replace("rec/rx2", "rec/rx3"), "s.yml",
                           "different sample rates")
        # a single-channel recording (no surveillance)
        self.rec("rx4", 1, 2.5e6, 1.87e9)
        self.assertOneLine(RecordingError, self.RX.replace("rec/rx2", "rec/rx4"), "rx4.sigmf-meta",
                           "need at least 2")
        with self.assertRaises(ValueError):
            write_scenario(os.path.join(self.dir, "w.yml"), [], None)

    def test_single_element_has_no_array(self):
        self.rec("m1", 2, 2.5e6, 1.85e9)
        sc = read_scenario(self.yml(self.RX.replace("rec/rx1", "rec/m1")))
        self.assertEqual(sc.receivers[0]["num_elements"], 1)
        self.assertIsNone(sc.receivers[0]["array"])


if __name__ == "__main__":
    gr_unittest.run(qa_scenario)
