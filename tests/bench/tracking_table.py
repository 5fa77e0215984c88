#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The error table of docs/tracking.md: p50/p90/max (m) per method on synthetic detections of
the simulator's two preset flights (python/bistatic/qa_fixtures.py), three seeds.

    PYTHONPATH=build/test_modules python3 tests/bench/tracking_table.py [--sigma 0.2]
"""

import argparse
import logging

import numpy as np

from gnuradio.bistatic.qa_fixtures import (position_errors_m, preset_receivers, preset_trajectory,
                                           synthesize_detections)
from gnuradio.bistatic.scene import PRESETS
from gnuradio.bistatic.tracking.engine import Tracker

CASES = [("paper, known start", "paper", True), ("paper, AoA start", "paper", False),
         ("baseline, known start", "baseline", True), ("aoa triangulation", "aoa", False),
         ("fusion, known start", "fusion", True), ("fusion, AoA start", "fusion", False)]


def measure(seeds=(0, 1, 2), doppler_sigma_hz=0.2, p_false=0.05, p_miss=0.05, aoa_sigma_deg=1.5):
    rec = preset_receivers()
    table = []
    for name in PRESETS:
        traj = preset_trajectory(name)
        dets = [synthesize_detections(rec, traj, doppler_sigma_hz=doppler_sigma_hz, p_false=p_false,
                                      p_miss=p_miss, aoa_sigma_deg=aoa_sigma_deg,
                                      time_offsets_s={"rx2": 0.013}, seed=s) for s in seeds]
        for label, method, known in CASES:
            e = np.concatenate([position_errors_m(Tracker(
                rec, method, traj.position(0.0) if known else None).run(d), traj) for d in dets])
            table.append((name, label, float(np.percentile(e, 50)), float(np.percentile(e, 90)),
                          float(e.max())))
    return table


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sigma", type=float, default=0.2, help="Doppler noise, Hz (default 0.2)")
    a = p.parse_args()
    logging.basicConfig(level=logging.ERROR)
    print(f"{'trajectory':10s} {'case':24s} {'p50 m':>7s} {'p90 m':>7s} {'max m':>7s}")
    for name, label, p50, p90, mx in measure(doppler_sigma_hz=a.sigma):
        print(f"{name:10s} {label:24s} {p50:7.3f} {p90:7.3f} {mx:7.3f}")


if __name__ == "__main__":
    main()
