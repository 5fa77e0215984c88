#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""`gr-bistatic track` on recordings the module did not make: tests/bench/independent_recordings.py
writes them from the physics with numpy and the sigmf package (its own OFDM illuminator,
exact per-element path lengths, its own clutter, no annotations in the SigMF metadata), its
truth from the phases it applied. The CLI reads them as a user's recordings and tracks them to
the issue's known-start bound (p90 <= 0.10 m without an array), its Doppler to the truth's."""

import os
import shutil
import sys
import tempfile
import unittest

import numpy as np
from gnuradio.bistatic.testing import cli

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "bench"))

import independent_recordings  # noqa: E402


def p90_m(cwd, track):
    out = cli("evaluate", "--track", track, "--truth", "truth.csv", cwd=cwd).stdout
    return float(out.split("p90=")[1].split()[0])


class test_s_curve(unittest.TestCase):
    """A 16 s S-curve (2.6-3.5 m/s) at a paper-like geometry, one element per receiver."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bistatic_independent_")
        independent_recordings.make(cls.tmp, "s-curve", 16.0, 1, 0.0, "ofdm", "cf32_le", 1)
        cls.p90 = {}
        for m in ("fusion", "paper", "baseline"):
            cli("track", "scenario.yml", "--method", m, "--out", f"t_{m}.csv", cwd=cls.tmp)
            cls.p90[m] = p90_m(cls.tmp, f"t_{m}.csv")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_known_start_bound(self):
        self.assertLessEqual(self.p90["fusion"], 0.10, self.p90)

    def test_default_never_loses(self):
        self.assertLessEqual(self.p90["fusion"],
                             1.10 * min(self.p90["paper"], self.p90["baseline"]), self.p90)

    def test_doppler_follows_the_applied_phase(self):
        track = np.genfromtxt(os.path.join(self.tmp, "t_fusion.csv"), delimiter=",", names=True,
                              dtype=None, encoding="utf-8")
        truth = np.genfromtxt(os.path.join(self.tmp, "truth.csv"), delimiter=",", names=True)
        for rx in ("rx1", "rx2"):
            f = np.interp(track["time_s"], truth["time_s"], truth[f"doppler_{rx}_hz"])
            err = np.abs(track[f"doppler_{rx}_hz"] - f)
            self.assertLess(np.percentile(err, 90), 0.2, rx)


if __name__ == "__main__":
    unittest.main()
