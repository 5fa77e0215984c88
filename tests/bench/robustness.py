#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Accuracy off the demo's beaten track: simulate variants of the scene (another geometry,
the real LTE capture at 1.92 MS/s, 2-element rotated arrays, a weaker echo, a flight across
the arrays' axis, extra movers), replay each with every method, print the p90 errors.

    /usr/bin/python3 tests/bench/robustness.py [--out DIR] [--keep] [NAME ...]

About 1 minute per variant on the 2-core machine (simulation included). The recordings (about
3 GB per variant) are deleted once tracked unless --keep; the tracks and truth stay.
"""

import argparse
import os
import sys
import time

from gnuradio.bistatic import demo, evaluate, replay, simulate
from gnuradio.bistatic import scene as S

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(HERE, "..", "..", "..", "shared"))
CAPTURE = os.path.join(SHARED, "data", "f1860_s1.92_g0_1s_strong.bin")


def site(name, pos, ill, fc, m=4, axis=0.0):
    return S.ReceiverSite(name, pos, ill, fc, m, axis_deg=axis, cell_id=142 if name == "rx1" else 86)


def variants():
    u, tri = S.preset_trajectory("u-shape"), S.preset_trajectory("triangle")
    same_side = [site("rx1", (0, 0), (-140, 145), 1.85e9), site("rx2", (40, 0), (190, 160), 1.87e9)]
    rotated = [site("rx1", (0, 0), (-140, 145), 1.85e9, 2, 30.0),
               site("rx2", (40, 0), (230, -100), 1.87e9, 2, -20.0)]
    across = S.WaypointTrajectory([[-10, 30], [20, 12], [50, -15], [30, -35]], [4.0, 4.0, 3.0])
    return {
        "enbs-same-side-u": dict(scene=S.Scene(receivers=same_side, target=u)),
        "enbs-same-side-triangle": dict(scene=S.Scene(receivers=same_side, target=tri)),
        "capture-1.92MS": dict(scene=S.preset_scene("u-shape"), sample_rate_hz=1.92e6,
                               illuminator="capture:" + CAPTURE),
        "2-elements-rotated-cf32": dict(scene=S.Scene(receivers=rotated, target=tri),
                                        datatype="cf32_le"),
        "weak-echo-rcs0.002": dict(scene=S.preset_scene("u-shape", target_rcs_m2=0.002)),
        "across-the-axis": dict(scene=S.Scene(receivers=S.preset_receivers(), target=across)),
        "extra-movers": dict(scene=S.preset_scene("triangle", extra_movers=True)),
    }


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="robustness")
    ap.add_argument("--keep", action="store_true", help="keep the recordings")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args(argv)
    for name, kw in variants().items():
        if a.names and name not in a.names:
            continue
        folder = os.path.join(a.out, name)
        t0 = time.monotonic()
        scenario = simulate.simulate(out_dir=folder, **kw)
        outputs = [(m, s, os.path.join(folder, f"track_{m}_{s}.csv")) for m, s, _ in demo.CASES]
        replay.run(scenario, outputs)
        truth = os.path.join(folder, "truth.csv")
        p90 = " ".join(f"{m}-{s}={evaluate.evaluate(p, truth)['p90_m']:.3f}" for m, s, p in outputs)
        print(f"{name:24s} {time.monotonic() - t0:5.0f} s  p90 m: {p90}", flush=True)
        if not a.keep:
            for f in os.listdir(folder):
                if f.endswith(".sigmf-data"):
                    os.remove(os.path.join(folder, f))


if __name__ == "__main__":
    main(sys.argv[1:])
