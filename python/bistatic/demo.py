# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""`gr-bistatic demo`: the paper's experiment end to end on simulated recordings.

For each trajectory: simulate, replay once with every (method, start) attached, evaluate each
track against truth, then write the report with the paper's table beside ours.
"""

import os

from . import evaluate, replay, report, simulate
from .names import PRESETS

# (method, start, label): the paper's four cases and our fusion tracker
CASES = (
    ("paper", "scenario", "paper, known start"),
    ("paper", "aoa", "paper, start from AoA"),
    ("baseline", "scenario", "baseline (highest peak), known start"),
    ("aoa", "aoa", "AoA triangulation"),
    ("fusion", "scenario", "fusion EKF+RTS, known start"),
    ("fusion", "aoa", "fusion EKF+RTS, start from AoA"),
)


def run(progress, out_dir="demo", duration_s=None, elements=4, seed=1):
    """progress: a factory of progress(done_s, total_s) context managers (cli.Progress)."""
    os.makedirs(out_dir, exist_ok=True)
    cases, spectrograms = [], []
    for preset in PRESETS:
        folder = os.path.join(out_dir, preset)
        with progress(f"{preset}: simulate") as p:
            scenario = simulate.simulate(preset=preset, duration_s=duration_s, elements=elements,
                                         out_dir=folder, seed=seed, progress=p)
        outputs = [(m, s, os.path.join(folder, f"track_{m}_{s}.csv")) for m, s, _ in CASES]
        raster_dir = os.path.join(folder, "raster")
        with progress(f"{preset}: track") as p:
            result = replay.run(scenario, outputs, raster_dir=raster_dir, progress=p)
        if result.interrupted:  # the tracks so far are on disk; no report of half a demo
            raise KeyboardInterrupt
        for (method, start, _), rows in zip(CASES, result.rows):
            if rows == 0:
                raise RuntimeError(f"{preset}: {method}, start {start}: no track: "
                                   f"{result.no_track_reason(start)}")
        config = result.config
        truth = os.path.join(folder, "truth.csv")
        for (method, start, label), (_, _, csv_path) in zip(CASES, outputs):
            cases.append(dict(trajectory=preset, method=f"{method}-{start}", label=label,
                              track_csv=csv_path, truth_csv=truth))
        spectrograms.append(dict(trajectory=preset, raster_dir=raster_dir, config=config))
    path = report.write_report(os.path.join(out_dir, "report"), cases, spectrograms=spectrograms)
    print_table(cases)
    print(f"report: {path}")
    return 0


def print_table(cases):
    print(f"{'trajectory':10s} {'case':40s} {'p50 m':>7s} {'p90 m':>7s} {'max m':>7s}")
    for c in cases:
        st = evaluate.evaluate(c["track_csv"], c["truth_csv"])
        print(f"{c['trajectory']:10s} {c['label']:40s} {st['p50_m']:7.3f} {st['p90_m']:7.3f} "
              f"{st['max_m']:7.3f}")
