#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""scene_source block and the simulate job (scene_source -> sigmf_sink)."""

import csv
import os
import shutil
import tempfile

import numpy as np
import pmt
from gnuradio import gr, gr_unittest, blocks

from gnuradio.bistatic import scene
from gnuradio.bistatic.scene_source import scene_source
from gnuradio.bistatic.scenario import read_scenario
from gnuradio.bistatic.sigmf_io import SigmfRecording, sigmf_source
from gnuradio.bistatic.simulate import simulate, OUTPUT_SCALE


class qa_scene_source(gr_unittest.TestCase):

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qa_scene_source_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_block_outputs_and_eos(self):
        tb = gr.top_block()
        sc = scene.preset_scene("triangle", elements=2, duration_s=0.1, noise=False)
        src = scene_source(sc, 1, 2.5e6, seed=3)
        self.assertEqual(src.num_channels, 3)
        sinks = [blocks.vector_sink_c() for _ in range(3)]
        for c, s in enumerate(sinks):
            tb.connect((src, c), s)
        tb.run()
        n = 250000
        # the same samples as the plain class (noise off: its draws follow the chunks)
        want = scene.ReceiverSynth(sc, 1, 2.5e6, 3).generate(n)
        for c, s in enumerate(sinks):
            d = np.array(s.data(), np.complex64)
            self.assertEqual(len(d), n)
            np.testing.assert_allclose(d, want[c], rtol=0, atol=0.02)
            tags = [t for t in s.tags() if pmt.symbol_to_string(t.key) == "eos"]
            self.assertEqual([t.offset for t in tags], [n - 1])
        self.assertEqual(scene_source("u-shape", 0, duration_s=0.5).total_samples, 1250000)
        with self.assertRaises(ValueError):
            scene_source("circle")
        with self.assertRaises(ValueError):
            scene_source("u-shape", receiver_index=5)

    def test_simulate_writes_recordings_truth_scenario(self):
        calls = []
        out = os.path.join(self.dir, "sim")
        p = simulate("u-shape", duration_s=0.3, elements=2, out_dir=out, seed=2,
                     progress=lambda done, total: calls.append((done, total)))
        self.assertEqual(p, os.path.join(out, "scenario.yml"))
        self.assertEqual(calls[-1], (0.3, 0.3))
        sc = read_scenario(p)
        self.assertEqual([r["name"] for r in sc.receivers], ["rx1", "rx2"])
        self.assertEqual([r["carrier_hz"] for r in sc.receivers], [1.85e9, 1.87e9])
        self.assertEqual([r["num_elements"] for r in sc.receivers], [2, 2])
        np.testing.assert_allclose(sc.initial_position_m, [-5.0, 44.0], atol=1e-6)
        for r, path in zip(sc.receivers, sc.recordings):
            rec = SigmfRecording(path)
            self.assertEqual((rec.num_samples, rec.num_channels, rec.datatype),
                             (750000, 3, "ci16_le"))
            x = rec.read(0, 750000)
            # unit noise power becomes OUTPUT_SCALE^2: the reference at 55 dB DNR
            ref_db = 10 * np.log10(np.mean(np.abs(x[0]) ** 2) / OUTPUT_SCALE ** 2)
            self.assertAlmostEqual(ref_db, 55.0, delta=1.0)
        with open(os.path.join(out, "truth.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], ["time_s", "x_m", "y_m", "doppler_rx1_hz", "doppler_rx2_hz"])
        self.assertEqual(len(rows), 1 + 31)
        self.assertEqual([float(r[0]) for r in rows[1:4]], [0.0, 0.01, 0.02])
        tr = scene.preset_trajectory("u-shape")
        np.testing.assert_allclose([float(v) for v in rows[-1][1:3]], tr.position(0.3), atol=1e-3)
        # the recordings replay through sigmf_source with the eos tag
        tb = gr.top_block()
        src = sigmf_source(sc.recordings[0])
        sink = blocks.vector_sink_c()
        tb.connect((src, 0), sink)
        for c in range(1, 3):
            tb.connect((src, c), blocks.null_sink(gr.sizeof_gr_complex))
        tb.run()
        self.assertEqual([t.offset for t in sink.tags() if pmt.symbol_to_string(t.key) == "eos"],
                         [749999])


if __name__ == "__main__":
    gr_unittest.run(qa_scene_source)
