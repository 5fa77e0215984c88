# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The `simulate` job: a scene -> one SigMF recording per receiver, truth.csv, scenario.yml.

It runs the GNU Radio flowgraph scene_source -> sigmf_sink for every receiver
(one top block, the receivers in parallel), the same blocks GRC uses.
"""

import math
import os
import time

import numpy as np
from gnuradio import gr

from . import scene as scene_mod
from .scenario import write_scenario
from .scene_source import make_scene, scene_source
from .sigmf_io import sigmf_sink

# Recorded amplitude: the simulator's unit noise power becomes 1/8192 rms, i.e.
# 4 LSB in ci16_le; the 55 dB direct path then peaks near 1/3 of full scale.
OUTPUT_SCALE = 2.0 ** -13
TRUTH_STEP_S = 0.01


def write_truth(path, scene, step_s=TRUTH_STEP_S):
    rows = scene.truth(step_s)
    with open(path, "w", encoding="utf-8") as f:
        f.write("time_s,x_m,y_m\n")
        for t, x, y in rows:
            f.write(f"{t:.2f},{x:.4f},{y:.4f}\n")
    return path


def simulate(preset="u-shape", duration_s=None, elements=4, out_dir="sim", sample_rate_hz=2.5e6,
             seed=1, illuminator="synthetic", datatype="ci16_le", progress=None,
             extra_movers=False, scene=None, output_scale=OUTPUT_SCALE):
    """Simulate a scene and write it to out_dir; returns the path of scenario.yml.

    preset: "u-shape" | "triangle" (ignored when scene, a scene.Scene, is given).
    duration_s: None = the trajectory's duration. elements: M surveillance
    elements per receiver. illuminator: "synthetic" or "capture:<path>".
    datatype: "ci16_le" (default: half the size of cf32) or "cf32_le".
    progress: optional callable progress(done_s, total_s), called a few times a second.
    """
    if duration_s is not None and not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    if int(elements) < 1:
        raise ValueError(f"elements must be >= 1, got {elements}")
    sc = scene if scene is not None else make_scene(preset, int(elements), duration_s, extra_movers)
    if scene is not None and duration_s is not None:
        sc = scene_mod.Scene(**{**sc.__dict__, "duration_s": float(duration_s)})
    os.makedirs(out_dir, exist_ok=True)
    tb = gr.top_block("bistatic_simulate")
    # keep the Python blocks referenced: the flowgraph does not keep them alive
    sources, sinks, receivers = [], [], []
    for i, rx in enumerate(sc.receivers):
        src = scene_source(sc, i, sample_rate_hz, seed, illuminator=illuminator,
                           output_scale=output_scale)
        snk = sigmf_sink(os.path.join(out_dir, rx.name), sample_rate_hz, rx.carrier_hz,
                         src.num_channels, datatype)
        for c in range(src.num_channels):
            tb.connect((src, c), (snk, c))
        sources.append(src)
        sinks.append(snk)
        cfg = rx.config()
        cfg["recording"] = os.path.join(out_dir, rx.name + ".sigmf-meta")
        receivers.append(cfg)
    total_s = sc.duration_s
    total_n = int(round(total_s * sample_rate_hz))
    tb.start()
    try:
        # poll from this thread (a second thread blocked in tb.wait() could hold
        # the GIL the Python blocks need); the sinks' counts say when all is written
        last, last_change = -1, time.monotonic()
        while True:
            done = min(s.samples_written for s in sinks)
            if all(s.finished for s in sinks):
                break
            if done != last:
                last, last_change = done, time.monotonic()
                if progress is not None:
                    progress(done / sample_rate_hz, total_s)
            elif time.monotonic() - last_change > 60:
                raise RuntimeError(f"simulation stalled at {done / sample_rate_hz:.2f} s")
            time.sleep(0.2)
        tb.wait()
        for s in sinks:
            s.close()
    except BaseException:
        tb.stop()
        tb.wait()
        raise
    if progress is not None:
        progress(total_s, total_s)
    for s in sinks:
        if s.samples_written != total_n:
            raise RuntimeError(f"{s.writer.data_path}: wrote {s.samples_written} of {total_n} samples")
    write_truth(os.path.join(out_dir, "truth.csv"), sc)
    p0 = sc.target.position(0.0)
    return write_scenario(os.path.join(out_dir, "scenario.yml"), receivers,
                          initial_position_m=[float(p0[0]), float(p0[1])], processing={})
