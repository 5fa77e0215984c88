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
    """time_s,x_m,y_m, then doppler_<receiver>_hz (Scene.truth_doppler_hz), every step_s."""
    rows = scene.truth(step_s)
    dop = scene.truth_doppler_hz(rows[:, 0])
    names = list(dop)
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(["time_s", "x_m", "y_m"] + [f"doppler_{n}_hz" for n in names]) + "\n")
        for k, (t, x, y) in enumerate(rows):
            f.write(f"{t:.2f},{x:.4f},{y:.4f}" + "".join(f",{dop[n][k]:.4f}" for n in names) + "\n")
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
            failed = [s.error for s in sinks if s.error]
            if failed:
                raise RuntimeError(failed[0])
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
    except KeyboardInterrupt:
        tb.stop()
        tb.wait()
        for s in sinks:  # complete recordings of what was written, with their metadata
            s.close()
        # the receivers' threads stop where each is: cut every recording to the shortest so
        # that they all end where the scenario and the truth say
        written_n = min(s.samples_written for s in sinks)
        for s in sinks:
            s.writer.truncate(written_n)
        written_s = written_n / sample_rate_hz
        scenario = None
        if written_s > 0:
            scenario = _write_outputs(out_dir, scene_mod.Scene(
                **{**sc.__dict__, "duration_s": written_s}), receivers)
        raise SimulationInterrupted(written_s, total_s, scenario) from None
    except BaseException:
        tb.stop()
        tb.wait()
        raise
    if progress is not None:
        progress(total_s, total_s)
    for s in sinks:
        if s.samples_written != total_n:
            raise RuntimeError(f"{s.writer.data_path}: wrote {s.samples_written} of {total_n} samples")
    return _write_outputs(out_dir, sc, receivers)


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C during simulate(): the recordings hold what was written (written_s of total_s
    seconds, the receivers' shortest) and scenario (its path, None if nothing was written) with
    truth.csv describe them, so they can be tracked."""

    def __init__(self, written_s, total_s, scenario):
        super().__init__(f"interrupted after {written_s:.1f} of {total_s:.1f} s")
        self.written_s, self.total_s, self.scenario = written_s, total_s, scenario


def _write_outputs(out_dir, sc, receivers):
    """truth.csv and scenario.yml of a simulated scene; returns the scenario's path."""
    write_truth(os.path.join(out_dir, "truth.csv"), sc)
    p0 = sc.target.position(0.0)
    return write_scenario(os.path.join(out_dir, "scenario.yml"), receivers,
                          initial_position_m=[float(p0[0]), float(p0[1])], processing={})


# --------------------------------------------------------------------------
# scene file: the user's own geometry and flight for `simulate --scene`
# --------------------------------------------------------------------------
_SCENE_TOP_KEYS = {"receivers", "target", "duration_s", "movers"}
_SCENE_LEVEL_KEYS = {"reference_dnr_db", "leakage_dnr_db", "site_dnr_db", "clutter_paths",
                     "rotors", "rotor_rate_hz", "rotor_peak_doppler_hz", "rotor_level_db",
                     "echo_multipath_db", "target_height_m", "receiver_height_m"}
_SCENE_RX_KEYS = {"name", "position_m", "illuminator_m", "carrier_hz", "array", "cell_id", "cfo_hz",
                  "clock_ppm"}
_SCENE_ARRAY_KEYS = {"num_elements", "spacing_m", "axis_deg", "phase_errors_deg", "gain_errors_db"}
_SCENE_TARGET_KEYS = {"waypoints_m", "speeds_mps", "turn_s", "rcs_m2", "hold_s"}


def read_scene(path, preset="u-shape", elements=4, extra_movers=False):
    """A scene.Scene from a YAML scene file (see docs/simulator.md, "Scene file").

    Every section is optional: without receivers the preset's two sites (with `elements`
    array elements), without target.waypoints_m the preset's trajectory. Unknown keys are
    warned about and ignored; bad values raise ScenarioError naming the file.
    """
    from .scenario import ScenarioError, load_yaml_mapping, warn_unknown_keys

    path = os.fspath(path)
    doc = load_yaml_mapping(path, "scene file")

    def section(d, where, known):
        if d is None:
            return {}
        if not isinstance(d, dict):
            raise ScenarioError(f"{path}: {where} must be a mapping")
        warn_unknown_keys(path, f"{where}." if where else "", d, known)
        return d

    def number(v, where, positive=False):
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = math.nan
        if not math.isfinite(x) or (positive and x <= 0):
            raise ScenarioError(f"{path}: {where} must be a {'positive ' if positive else ''}"
                                f"number, got {v!r}")
        return x

    section(doc, "", _SCENE_TOP_KEYS | _SCENE_LEVEL_KEYS)
    try:
        if doc.get("receivers") is None:
            receivers = scene_mod.preset_receivers(int(elements))
        else:
            if not isinstance(doc["receivers"], list) or not doc["receivers"]:
                raise ScenarioError(f"{path}: receivers must be a non-empty list")
            receivers = []
            for i, r in enumerate(doc["receivers"]):
                r = section(r, f"receivers[{i}]", _SCENE_RX_KEYS)
                arr = section(r.get("array"), f"receivers[{i}].array", _SCENE_ARRAY_KEYS)
                for key in ("position_m", "illuminator_m", "carrier_hz"):
                    if key not in r:
                        raise ScenarioError(f"{path}: receivers[{i}]: missing {key}")
                kw = dict(num_elements=int(arr.get("num_elements", elements)),
                          axis_deg=number(arr.get("axis_deg", 0.0), f"receivers[{i}].array.axis_deg"))
                if "spacing_m" in arr:
                    kw["spacing_m"] = number(arr["spacing_m"], f"receivers[{i}].array.spacing_m", True)
                if "cell_id" in r:
                    kw["cell_id"] = int(r["cell_id"])
                if "cfo_hz" in r:
                    kw["cfo_hz"] = number(r["cfo_hz"], f"receivers[{i}].cfo_hz")
                if "clock_ppm" in r:
                    kw["clock_ppm"] = number(r["clock_ppm"], f"receivers[{i}].clock_ppm")
                for key in ("phase_errors_deg", "gain_errors_db"):
                    if arr.get(key) is not None:
                        kw[key] = arr[key]
                receivers.append(scene_mod.ReceiverSite(
                    str(r.get("name", f"rx{i + 1}")), r["position_m"], r["illuminator_m"],
                    number(r["carrier_hz"], f"receivers[{i}].carrier_hz", True), **kw))
            names = [rx.name for rx in receivers]
            if len(set(names)) != len(names):
                raise ScenarioError(f"{path}: two receivers with the same name ({', '.join(names)})")
        t = section(doc.get("target"), "target", _SCENE_TARGET_KEYS)
        if "waypoints_m" in t:
            trajectory = scene_mod.WaypointTrajectory(
                t["waypoints_m"], t.get("speeds_mps", 3.0),
                number(t.get("turn_s", 1.0), "target.turn_s"), hold_s=t.get("hold_s"))
        else:
            trajectory = scene_mod.preset_trajectory(preset)
        kw = {k: doc[k] for k in _SCENE_LEVEL_KEYS if k in doc}
        for k in ("clutter_paths", "rotors"):
            if k in kw:
                kw[k] = int(kw[k])
        if "rcs_m2" in t:
            kw["target_rcs_m2"] = number(t["rcs_m2"], "target.rcs_m2", True)
        if doc.get("duration_s") is not None:
            kw["duration_s"] = number(doc["duration_s"], "duration_s", True)
        movers = doc.get("movers", extra_movers)
        return scene_mod.Scene(receivers=receivers, target=trajectory,
                               movers=scene_mod.preset_movers() if movers else [],
                               name=os.path.splitext(os.path.basename(path))[0], **kw)
    except ScenarioError:
        raise
    except (TypeError, ValueError) as e:  # the model's own checks, e.g. equal waypoints
        raise ScenarioError(f"{path}: {str(e).splitlines()[0]}") from None
