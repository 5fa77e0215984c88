#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Why a method is metres off on a cached scene: per grid step, the truth's Doppler (truth.csv,
the scene's path length rates) and, per method, the position error, the error of the Doppler
the method was given (the gap filler's, the highest peak's) and of the Doppler its track
implies (its state's velocity at its own position), with the row's flags.

    PYTHONPATH=build/test_modules /usr/bin/python3 tests/bench/fusion_residuals.py \\
        /work/coord/campaign/cache/known-start-M1-06.zip [--methods fusion,baseline] \\
        [--every 10] [--from 15] [--to 17]

The first lines give per method the p90 of the position error and, per receiver, the p90 of
both Doppler errors. The scene runs with the known start (the campaign's "scenario" case).
"""

import argparse
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main(argv=None):
    import campaign
    import detection_cache
    from gnuradio.bistatic import evaluate, geometry
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache", help="a scene's detection cache (ID.zip)")
    ap.add_argument("--methods", default="fusion,baseline")
    ap.add_argument("--every", type=int, default=10, help="print every Nth grid step")
    ap.add_argument("--from", dest="t0", type=float, default=-np.inf)
    ap.add_argument("--to", dest="t1", type=float, default=np.inf)
    a = ap.parse_args(argv)
    try:
        cache = detection_cache.read(a.cache)
        with tempfile.TemporaryDirectory() as tmp:
            truth_csv = os.path.join(tmp, "truth.csv")
            with open(truth_csv, "w") as f:
                f.write(cache.files["truth.csv"])
            truth = evaluate.read_truth(truth_csv)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"fusion_residuals: {a.cache}: {e}")
    config = cache.configs["all"]
    names = config.names
    msgs = cache.detections(names)
    out = {}
    for method in a.methods.split(","):
        # the campaign's "scenario" case: the known start
        rows = campaign.track_cached(msgs, config, method, "scenario")
        t = np.array([r.time_s for r in rows])
        p = np.array([[r.x_m, r.y_m] for r in rows])
        v = np.array([[r.vx_mps, r.vy_mps] for r in rows])
        given = np.array([[r.doppler_hz[n] for n in names] for r in rows])
        x_true, y_true = evaluate.truth_at(truth, t)
        err = np.hypot(p[:, 0] - x_true, p[:, 1] - y_true)
        f_true = np.stack([np.interp(t, truth["time_s"], truth["doppler_hz"][n])
                           for n in names], 1)
        f_state = np.array([[geometry.doppler_and_gradient(
            pp[0], pp[1], vv[0], vv[1], np.asarray(rx.illuminator_m, float),
            np.asarray(rx.position_m, float), geometry.wavelength_m(rx.carrier_hz))[0]
            for rx in config.receivers] for pp, vv in zip(p, v)])
        out[method] = (t, err, given - f_true, f_state - f_true, f_true, rows)
        print(f"{method}: p90 {np.percentile(err, 90):.3f} m; Doppler error p90 per receiver "
              f"(Hz): given {np.round(np.percentile(np.abs(given - f_true), 90, axis=0), 3)}, "
              f"state {np.round(np.percentile(np.abs(f_state - f_true), 90, axis=0), 3)}")
    first = out[a.methods.split(",")[0]]
    for k in range(0, len(first[0]), max(a.every, 1)):
        if not a.t0 <= first[0][k] <= a.t1:
            continue
        line = f"{first[0][k]:7.2f} truth " + " ".join(f"{x:7.2f}" for x in first[4][k]) + " |"
        for method, (t, err, dg, ds, _, rows) in out.items():
            j = min(k, len(t) - 1)
            line += (f" {method[:3]} e {err[j]:6.3f} given " +
                     " ".join(f"{x:+6.2f}" for x in dg[j]) + " state " +
                     " ".join(f"{x:+6.2f}" for x in ds[j]) + " |")
        print(line, " ".join(first[5][k].flags))
    return 0


if __name__ == "__main__":
    sys.exit(main())
