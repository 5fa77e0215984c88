#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The campaign's detection cache (tests/bench/detection_cache.py) and its offline rescoring
(campaign.py --retrack): the cache keeps every message and configuration exactly, and the
tracker run offline on it writes the same track, byte for byte, as the replay's trackers did
on the recordings (one scene, every method and start, through replay.run and through the
campaign's own multi-scenario graph); and the campaign's unobservable flag on a hand-made
geometry."""

import filecmp
import os
import shutil
import sys
import tempfile
import unittest

import numpy as np
import pmt

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "bench"))

import campaign  # noqa: E402
import detection_cache  # noqa: E402
from gnuradio.bistatic import detection, simulate  # noqa: E402
from gnuradio.bistatic.config import DetectorGrid, Receiver, ResolvedConfig  # noqa: E402
from gnuradio.bistatic.tracking.records import Detections  # noqa: E402


def a_detection(receiver, t):
    return Detections(receiver=receiver, time_s=t, hop_index=7, valid=True, flags=("eos",),
                      doppler_hz=np.array([12.25, -40.5]), magnitude=np.array([3.0, 2.0]),
                      threshold=np.array([1.5, 1.5]), snr_db=np.array([9.1, 6.0]),
                      delay_samples=np.array([3, 11], np.int32), baseline_doppler_hz=12.25,
                      baseline_magnitude=3.0,
                      snapshots=np.array([[1 + 2j, 3 - 1j], [0.5j, -1]], np.complex64),
                      array_calibrated=None)


class test_cache_pieces(unittest.TestCase):
    def test_messages_round_trip(self):
        blobs = [b"", b"\x00\x01", bytes(range(256)) * 3]
        self.assertEqual(detection_cache.unpack_messages(detection_cache.pack_messages(blobs)),
                         blobs)
        packed = detection_cache.pack_messages([b"abcdef"])
        for cut in (2, 7):   # inside the length, inside the message
            with self.assertRaises(ValueError):
                detection_cache.unpack_messages(packed[:cut])

    def test_scene_cache_round_trip(self):
        cfg = ResolvedConfig("s.yml", [Receiver("rx1", [0.0, 0.1], [-140.0, 145.0], 1.85e9, 2,
                                                {"spacing_m": 0.081, "axis_deg": 3.5}, "a"),
                                       Receiver("rx2", [40.0, 0.0], [230.0, -100.0], 1.87e9)],
                             1.92e6, [1.0 / 3, 44.0], 0.05,
                             DetectorGrid(0.0500005, 0.5, 128, 200.0, 2.0),
                             {"tracker": {"gate_hz": 3.0}, "caf_detector": {}})
        dets = [a_detection("rx2", 0.3), a_detection("rx1", 0.1 + 1e-12), a_detection("rx2", 0.35)]
        msgs = [pmt.serialize_str(detection.to_pmt(d)) for d in dets]
        cache = detection_cache.SceneCache({"id": "x", "cases": [["fusion", "scenario"]]},
                                           {"all": cfg}, {"truth.csv": "time_s\n0\n"}, msgs,
                                           [detection_cache.receiver_of(detection.to_pmt(d))
                                            for d in dets])
        self.assertEqual(cache.receivers, ["rx2", "rx1", "rx2"])
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "x.zip")
            detection_cache.write(path, cache)
            back = detection_cache.read(path)
            self.assertEqual(back.configs["all"], cfg)   # every float exactly
            self.assertEqual(back.files, cache.files)
            self.assertEqual(back.messages, msgs)
            got = [detection.from_pmt(m) for m in back.detections(["rx2"])]
            self.assertEqual([d.time_s for d in got], [0.3, 0.35])
            d = detection.from_pmt(back.detections()[1])
            self.assertEqual(d.time_s, 0.1 + 1e-12)
            np.testing.assert_array_equal(d.snapshots, dets[1].snapshots)
            np.testing.assert_array_equal(d.delay_samples, [3, 11])
            with open(path, "wb") as f:
                f.write(b"not a zip")
            with self.assertRaises(ValueError):
                detection_cache.read(path)


class test_retrack_equals_replay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bistatic_cache_")
        cls.scene = os.path.join(cls.tmp, "replay", "scenes", "s")
        yml = simulate.simulate(preset="u-shape", duration_s=5, elements=2, out_dir=cls.scene,
                                sample_rate_hz=1.92e6, seed=3)
        cls.cases = campaign.cases_for(2, campaign.METHODS)

        def replay(runs, name):
            folder = os.path.join(cls.tmp, name)
            os.makedirs(folder)
            rec = detection_cache.recorder(2)
            configs = campaign.replay_subsets(
                runs, lambda s: campaign._outputs(folder, s, cls.cases), rec)
            return configs, rec, folder
        # replay.run (one scenario), then the campaign's own graph (two scenarios)
        cls.single = replay([("all", yml)], "single")
        cls.multi = replay([("all", yml), ("again", yml)], "multi")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def check(self, configs, rec, folder, subsets):
        files = {n: open(os.path.join(self.scene, n)).read() for n in ("scenario.yml",
                                                                       "truth.csv")}
        cache_path = os.path.join(folder, "s.zip")
        detection_cache.write(cache_path, detection_cache.SceneCache(
            {"id": "s", "cases": [list(c) for c in self.cases]}, configs, files,
            rec.messages, rec.receivers))
        # every receiver's every hop (5 s of recording, one message per hop, warm-up included):
        # a recorder that stops at the first detector's end loses the other's last hops
        hops = int(5.0 / configs["all"].detector.hop_s)
        for n in ("rx1", "rx2"):
            self.assertGreaterEqual(rec.receivers.count(n), hops)
        out = os.path.join(folder, "retrack")
        info = campaign.retrack_scene(cache_path, out, None)
        self.assertEqual(len(info["results"]), len(subsets) * len(self.cases))
        for subset in subsets:
            for m, s, csv in campaign._outputs(folder, subset, self.cases):
                again = os.path.join(out, "scenes", "s", os.path.basename(csv))
                self.assertGreater(os.path.getsize(csv), 2000, csv)
                self.assertTrue(filecmp.cmp(csv, again, shallow=False), f"{subset} {m}-{s}")

    def test_single_scenario_replay(self):
        self.check(*self.single, ["all"])

    def test_campaign_graph(self):
        self.check(*self.multi, ["all", "again"])


class test_observability(unittest.TestCase):
    """The campaign's unobservable flag on a hand-made truth: rx1 at (0, 0) with its eNB at
    (-100, 0), rx2 at (50, 0) with its eNB at (150, 0). On the x axis every bistatic bisector
    is the axis (cond(D) infinite); at (25, 30) the two rows mirror each other about x = 25,
    (-1.612, -1.001) and (1.612, -1.001) / lambda, so cond(D) = 1.612 / 1.001 = 1.6."""

    def test_seconds_and_longest_stretch(self):
        t = np.round(np.arange(1000) * 0.01, 2)
        x = np.full(t.size, 25.0)
        y = np.where(t < 2.0, 0.0, 30.0)              # 2 s on the axis
        f = np.where((t >= 3.0) & (t < 4.5), 0.5, 10.0)   # 1.5 s of both in the notch
        cfg = ResolvedConfig("s.yml", [Receiver("rx1", [0.0, 0.0], [-100.0, 0.0], 1.86e9),
                                       Receiver("rx2", [50.0, 0.0], [150.0, 0.0], 1.86e9)])
        with tempfile.TemporaryDirectory() as tmp:
            with open(os.path.join(tmp, "truth.csv"), "w") as fh:
                fh.write("time_s,x_m,y_m,doppler_rx1_hz,doppler_rx2_hz\n")
                for row in zip(t, x, y, f, -f):
                    fh.write(",".join(f"{v:.2f}" for v in row) + "\n")
            got = campaign.observability(tmp, cfg)
        self.assertAlmostEqual(got["cond_over_s"], 2.0, places=6)
        self.assertAlmostEqual(got["unobservable_s"], 3.5, places=6)
        self.assertAlmostEqual(got["unobservable_run_s"], 2.0, places=6)
        self.assertTrue(campaign.unobservable(got))
        self.assertFalse(campaign.unobservable(dict(got, unobservable_run_s=0.99)))


if __name__ == "__main__":
    unittest.main()
