#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""CPU cost of one redraw of track_plot's widget against the run's length (offscreen): the
buffers filled as the simulation GUI fills them (2 receivers, 20 hops/s, 3 detections a hop,
20 track rows/s), then 10 redraws at each length; prints the median CPU ms and how many of
them were full draws (the others blit).

    PYTHONPATH=build/test_modules /usr/bin/python3 tests/bench/track_plot_redraw.py
"""
import importlib
import os
import sys
import time
import types

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
import numpy as np
from PyQt5 import QtWidgets

tp = importlib.import_module("gnuradio.bistatic.track_plot")
from gnuradio.bistatic import scene
from gnuradio.bistatic.tracking.records import TrackRow


def main():
    app = QtWidgets.QApplication(sys.argv[:1])
    recv = scene.preset_scene("u-shape", 2).receiver_configs()
    data = tp.TrackPlotData(recv, 60.0)
    w = tp._make_widget(data, tp.truth_path("u-shape"), 2.0, "bench")
    w.timer.stop()
    w.resize(1000, 400)
    w.show()
    app.processEvents()
    traj = scene.preset_trajectory("u-shape")
    rng = np.random.default_rng(1)
    t, hop = 0.0, 0.05
    for T in (10, 40, 100, 200, 300):
        while t < T:
            for name in ("rx1", "rx2"):
                data.add_detections(types.SimpleNamespace(
                    valid=True, flags=(), time_s=t, receiver=name,
                    doppler_hz=rng.uniform(-150, 150, 3), baseline_doppler_hz=rng.uniform(-50, 50)))
            p = traj.position(t)
            data.add_rows([TrackRow(t, float(p[0]), float(p[1]), 0, 0, {"rx1": 10.0, "rx2": -5.0})])
            t += hop
        full0 = getattr(w, "full_draws", 0)
        ts = []
        for _ in range(10):
            data.version += 1
            a = time.process_time()
            w.redraw()
            app.processEvents()         # runs the draw_idle of a full draw
            ts.append(time.process_time() - a)
        print(f"run {T:4d} s, {len(data._rows_t)} rows: redraw {np.median(ts) * 1e3:.1f} ms CPU "
              f"(median of 10; full draws {getattr(w, 'full_draws', 10) - full0})", flush=True)


if __name__ == "__main__":
    main()
