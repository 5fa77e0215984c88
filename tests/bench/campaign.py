#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene campaign: accuracy of every tracking method on scenes drawn from classes with fixed
seeds (not hand-picked flights), per class and method.

    /usr/bin/python3 tests/bench/campaign.py [--quick] [--jobs 2] [--out DIR]
        [--methods fusion,paper,baseline,aoa] [--classes NAME,...] [--report-only] [--keep]
        [--reuse]

Each scene: random receiver and eNB placement (each receiver its own eNB; the median cond(D)
over the flight between 1.5 and 20, reported per scene), a random smooth flight (random
waypoints, legs at 1-8 m/s with slow legs and hovers, tight turns), RCS -10..0 dBsm; it is
simulated (1.92 MS/s, the real capture's rate), replayed once with every (method, start)
attached (the detections are computed once per scene), scored against truth.csv, and its
recordings deleted. The classes (CLASSES below) vary one thing each: arrays of 1, 2, 4 or 8
elements, element phase errors up to 20 deg and gain errors up to 2 dB, 120 s flights, a leg
along one receiver's iso-Doppler ellipse for >= 4 s, 3 receivers (also replayed with each
2-receiver subset), 4 receivers, the real LTE capture as illuminator, echo multipath and
sampling-clock offsets; cf32 and ci16 alternate.

Per class and case (method-start): p50/p90/max of the position error pooled over the class's
rows, the fraction of rows within 1 m, the worst scene's p90, and the p90 of the Doppler error
(the track's doppler_<rx>_hz columns against the truth's, from the scene's path phases).
Printed, written to OUT/results.md (for docs/results.md) and OUT/results.json, with plots in
OUT/plots (error CDFs per class; truth vs tracks of the worst scenes). Scenes already scored in
OUT are not run again (delete OUT/scenes/ID to redo one); --report-only rebuilds the table from
what is there; --keep keeps the recordings and --reuse replays them instead of simulating
again (to compare tracker versions on the same signals). Every scene runs in its own niced process (--jobs at a time).
The arrays are not calibrated from the direct path (receiver_chain's default);
BISTATIC_CAMPAIGN_CALIBRATE=1 in the environment replays with it (before/after).
"""

import argparse
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.environ.get("BISTATIC_SHARED_DIR", os.path.join(HERE, "..", "..", "..", "shared"))
CAPTURES = [os.path.join(SHARED, "data", "f1860_s1.92_g0_1s_strong.bin"),
            os.path.join(SHARED, "data", "f1860_s1.92_g0_1s.bin")]
SAMPLE_RATE_HZ = 1.92e6
METHODS = ("fusion", "paper", "baseline", "aoa")
COND_RANGE = (1.5, 20.0)


# --------------------------------------------------------------------------
# the classes: name -> (full count, quick count, description, parameters)
# --------------------------------------------------------------------------
CLASSES = {
    "known-start-M1": (12, 2, "known start, no array (1 element), 2 receivers",
                       dict(n_rx=2, elements=1, duration_s=(15, 25))),
    "known-start-M4": (8, 2, "known start, 4-element calibrated arrays",
                       dict(n_rx=2, elements=4, duration_s=(15, 20))),
    "flight-120s": (3, 0, "120 s flights, no array",
                    dict(n_rx=2, elements=1, duration_s=(120, 120))),
    "near-zero-4s": (8, 2, "one receiver near zero Doppler for >= 4 s (leg on its iso-Doppler "
                           "ellipse); half 1-element, half 4-element arrays with phase errors",
                     dict(n_rx=2, elements=(1, 4), duration_s=(18, 22), near_zero=True)),
    "M4-phase-errors": (8, 2, "4-element arrays, element phase errors up to 20 deg, gain "
                              "errors up to 2 dB",
                        dict(n_rx=2, elements=4, duration_s=(15, 20), array_errors=True)),
    "3rx": (6, 1, "3 receivers (each its own eNB), no array; also each 2-receiver subset",
            dict(n_rx=3, elements=1, duration_s=(15, 20))),
    "4rx": (3, 0, "4 receivers, no array", dict(n_rx=4, elements=1, duration_s=(15, 20))),
    "real-capture": (6, 1, "real LTE capture as illuminator, no array",
                     dict(n_rx=2, elements=1, duration_s=(15, 20), capture=True)),
    "arrays-2-8": (4, 1, "2- and 8-element calibrated arrays",
                   dict(n_rx=2, elements=(2, 8), duration_s=(15, 18))),
    "multipath-clock": (5, 1, "echo ground bounce (-6..-15 dB), clock offsets +-2 ppm, no array",
                        dict(n_rx=2, elements=1, duration_s=(15, 20), multipath=True)),
}


def cases_for(n_arrays, methods):
    """(method, start) pairs that make sense with n_arrays receivers with arrays."""
    out = [(m, "scenario") for m in ("fusion", "paper", "baseline") if m in methods]
    if n_arrays >= 2:
        out += [(m, "aoa") for m in ("fusion", "paper", "aoa") if m in methods]
    return out


def scene_specs(quick):
    """The campaign's scenes: ids, classes and seeds, interleaved across classes (a partial run
    covers every class)."""
    per_class = []
    for ci, (name, (full, q, _, _)) in enumerate(CLASSES.items()):
        n = q if quick else full
        per_class.append([dict(id=f"{name}-{k:02d}", cls=name, seed=1000 * (ci + 1) + k)
                          for k in range(n)])
    specs = []
    for group in itertools.zip_longest(*per_class):
        specs += [s for s in group if s is not None]
    return specs


# --------------------------------------------------------------------------
# scene generation
# --------------------------------------------------------------------------
def _median_cond(S, geometry, receivers, pts):
    links = [(r.illuminator_m, r.array_centre_m, r.wavelength_m) for r in receivers]
    conds = []
    for p in pts:
        sv = np.linalg.svd(geometry.doppler_matrix(p, links), compute_uv=False)
        conds.append(sv[0] / sv[-1] if sv[-1] > 0 else math.inf)
    return float(np.median(conds))


def _random_legs(rng, box_c, half, start, t_needed, speed=(1.0, 8.0)):
    """Waypoints, leg speeds and holds from start until t_needed seconds are flown."""
    wps, speeds, holds, t = [np.asarray(start, float)], [], [0.0], 0.0
    while t < t_needed:
        for _ in range(50):
            q = box_c + rng.uniform(-half, half, 2)
            if np.linalg.norm(q - wps[-1]) > 6.0:
                break
        v = rng.uniform(0.3, 1.0) if rng.random() < 0.15 else rng.uniform(*speed)
        hold = rng.uniform(1.0, 3.0) if rng.random() < 0.2 else 0.0
        t += np.linalg.norm(q - wps[-1]) / v + hold
        wps.append(q)
        speeds.append(v)
        holds.append(hold)
    return wps, speeds, holds


def _ellipse_arc(rng, rx, p0, length_m, step_m=1.0):
    """Points on rx's iso-range ellipse (foci eNB and receiver) through p0, length_m long."""
    tx, r = rx.illuminator_m, rx.position_m
    c = (tx + r) / 2
    e1 = (r - tx) / np.linalg.norm(r - tx)
    e2 = np.array([-e1[1], e1[0]])
    a = (np.linalg.norm(p0 - tx) + np.linalg.norm(p0 - r)) / 2
    f = np.linalg.norm(r - tx) / 2
    b = math.sqrt(max(a * a - f * f, 1e-9))
    q = p0 - c
    th = math.atan2(q @ e2 / b, q @ e1 / a)
    direction = 1 if rng.random() < 0.5 else -1
    pts, length = [p0], 0.0
    dth = direction * step_m / max(a, b) / 4
    while length < length_m:
        th += dth
        p = c + a * math.cos(th) * e1 + b * math.sin(th) * e2
        if np.linalg.norm(p - pts[-1]) >= step_m:
            length += np.linalg.norm(p - pts[-1])
            pts.append(p)
    return pts


def build_scene(spec):
    """(scene.Scene, scene info dict, simulate() keyword arguments) of a spec; deterministic."""
    from gnuradio.bistatic import geometry
    from gnuradio.bistatic import scene as S
    cls = CLASSES[spec["cls"]][3]
    rng = np.random.default_rng(spec["seed"])
    k = int(spec["id"].rsplit("-", 1)[1])
    elements = cls["elements"]
    M = elements[k % len(elements)] if isinstance(elements, tuple) else elements
    n_rx = cls["n_rx"]
    duration = float(rng.uniform(*cls["duration_s"]))
    array_errors = cls.get("array_errors") or (cls.get("near_zero") and M > 1)
    carriers = [1.85e9, 1.87e9, 1.84e9, 1.86e9]
    cells = [142, 86, 301, 17]
    for attempt in range(500):
        # receivers spread over 30-90 m, the flight area 25-50 m in front of them
        rxs = [np.zeros(2)]
        while len(rxs) < n_rx:
            q = rng.uniform(-1, 1) * np.array([90.0, 0.0]) + rng.uniform(-1, 1) * np.array([0.0, 35.0])
            if min(np.linalg.norm(q - r) for r in rxs) > 30.0:
                rxs.append(q)
        centroid = np.mean(rxs, axis=0)
        box_c = centroid + np.array([rng.uniform(-20, 20), rng.uniform(25, 50)])
        half = rng.uniform(18, 30)
        start = box_c + rng.uniform(-half, half, 2)
        sites = []
        for i, r in enumerate(rxs):
            bearing = rng.uniform(0, 2 * math.pi)
            enb = r + rng.uniform(120, 400) * np.array([math.cos(bearing), math.sin(bearing)])
            to_area = box_c - r
            axis = math.degrees(math.atan2(to_area[1], to_area[0])) - 90 + rng.uniform(-20, 20)
            kw = {}
            if M > 1 and array_errors:
                lim = rng.uniform(5, 20)
                kw["phase_errors_deg"] = tuple(rng.uniform(-lim, lim, M))
                kw["gain_errors_db"] = tuple(rng.uniform(-1, 1, M) * rng.uniform(0, 2))
            if cls.get("multipath"):
                kw["clock_ppm"] = float(rng.uniform(-2, 2))
            sites.append(S.ReceiverSite(f"rx{i + 1}", tuple(r), tuple(enb), carriers[i], M,
                                        axis_deg=axis, cell_id=cells[i], **kw))
        near = None
        if cls.get("near_zero"):
            kz = int(rng.integers(n_rx))
            v_arc = rng.uniform(1.5, 4.0)
            t_arc = rng.uniform(5.5, 7.0)
            t_pre = rng.uniform(3, 8)
            pre, sp_pre, h_pre = _random_legs(rng, box_c, half, start, t_pre)
            arc = _ellipse_arc(rng, sites[kz], pre[-1], v_arc * t_arc)
            post, sp_post, h_post = _random_legs(rng, box_c, half, arc[-1],
                                                 duration - t_pre - t_arc + 2)
            wps = pre + arc[1:] + post[1:]
            speeds = sp_pre + [v_arc] * (len(arc) - 1) + sp_post
            holds = h_pre + [0.0] * (len(arc) - 1) + h_post[1:]
            near = sites[kz].name
            turn = rng.uniform(0.3, 0.8)
        else:
            wps, speeds, holds = _random_legs(rng, box_c, half, start, duration + 2)
            turn = rng.uniform(0.3, 1.2)
        try:
            traj = S.WaypointTrajectory(wps, speeds, turn_s=turn, hold_s=holds)
        except ValueError:
            continue
        t = np.arange(0, duration, 0.1)
        pts = traj.position(t)
        # never over a receiver or an eNB; arrays see the whole flight on their broadside side
        ok = all(np.min(np.linalg.norm(pts - s.position_m, axis=1)) > 12.0 for s in sites)
        ok = ok and all(np.min(np.linalg.norm(pts - s.illuminator_m, axis=1)) > 40.0 for s in sites)
        if ok and M > 1:
            for s in sites:
                ang = geometry.angle_of_arrival_deg(pts, s.position_m, s.axis_deg)
                ang = (ang + 180) % 360 - 180
                ok = ok and bool(np.all((ang > 15) & (ang < 165)))
        if not ok:
            continue
        cond = _median_cond(S, geometry, sites, pts)
        if not COND_RANGE[0] <= cond <= COND_RANGE[1]:
            continue
        sc = S.Scene(receivers=sites, target=traj, duration_s=duration,
                     target_rcs_m2=10 ** (rng.uniform(-10, 0) / 10), name=spec["id"],
                     echo_multipath_db=float(rng.uniform(-15, -6)) if cls.get("multipath") else None)
        near_s = None
        if near:
            f = sc.truth_doppler_hz(np.arange(0, duration, 0.01))[near]
            low = np.abs(f) < 0.5
            runs = [len(list(g)) for v, g in itertools.groupby(low) if v]
            near_s = 0.01 * max(runs, default=0)
            if near_s < 4.0:
                continue
        break
    else:
        raise RuntimeError(f"{spec['id']}: no scene met the constraints in 500 draws")
    capture = CAPTURES[k % len(CAPTURES)] if cls.get("capture") else None
    info = dict(id=spec["id"], cls=spec["cls"], seed=spec["seed"], duration_s=round(duration, 2),
                receivers=n_rx, elements=M, cond_median=round(cond, 2),
                rcs_dbsm=round(10 * math.log10(sc.target_rcs_m2), 1),
                speed_max_mps=round(float(max(speeds)), 1), hover_s=round(float(sum(holds)), 1),
                near_zero_rx=near, near_zero_s=near_s,
                datatype="cf32_le" if k % 2 else "ci16_le",
                illuminator=os.path.basename(capture) if capture else "synthetic",
                max_phase_error_deg=(round(max(float(np.max(np.abs(s.phase_errors_deg)))
                                               for s in sites), 1) if array_errors and M > 1 else 0),
                multipath_db=(round(sc.echo_multipath_db, 1) if sc.echo_multipath_db is not None
                              else None),
                clock_ppm=[round(s.clock_ppm, 2) for s in sites] if cls.get("multipath") else None)
    sim_kw = dict(sample_rate_hz=SAMPLE_RATE_HZ, seed=spec["seed"], datatype=info["datatype"],
                  illuminator="capture:" + capture if capture else "synthetic")
    return sc, info, sim_kw


# --------------------------------------------------------------------------
# one scene (runs in its own process)
# --------------------------------------------------------------------------
def doppler_errors(track_csv, truth):
    """|track Doppler - truth Doppler| (Hz) over every receiver's column and row."""
    from gnuradio.bistatic import evaluate
    tr = evaluate.read_track(track_csv)
    errs = []
    for rx, f in tr["doppler_hz"].items():
        if rx not in truth["doppler_hz"]:
            continue
        ft = np.interp(tr["time_s"], truth["time_s"], truth["doppler_hz"][rx])
        e = np.abs(f - ft)
        errs.append(e[np.isfinite(e)])
    return np.concatenate(errs) if errs else np.zeros(0)


def replay_subsets(runs, outputs_of):
    """replay.run for several scenarios over the same recordings (a scene's receivers and
    subsets of them): one receiver_chain per receiver of the first (full) scenario, and per
    scenario and (method, start, csv) a tracker fed by the chains of that scenario's
    receivers only, so every receiver's detections are computed once."""
    import threading
    from gnuradio import gr
    from gnuradio.bistatic import replay
    from gnuradio.bistatic.config import resolve
    from gnuradio.bistatic.receiver_chain import receiver_chain
    from gnuradio.bistatic.scenario import read_scenario
    from gnuradio.bistatic.track_sink import track_sink
    from gnuradio.bistatic.tracking.blocks import tracker
    calibrate = os.environ.get("BISTATIC_CAMPAIGN_CALIBRATE", "0") == "1"
    if len(runs) == 1:
        return replay.run(runs[0][1], outputs_of(runs[0][0]), calibrate=calibrate)
    tb = gr.top_block("campaign_replay", catch_exceptions=False)
    full = read_scenario(runs[0][1])
    chains = {rx["name"]: receiver_chain(full, rx["name"], calibrate=calibrate)
              for rx in full.receivers}
    keep = []
    for subset, path in runs:
        scn = read_scenario(path)
        names = [rx["name"] for rx in scn.receivers]
        config = resolve(scn, [chains[n] for n in names])
        for method, start, csv_path in outputs_of(subset):
            trk = tracker(config, method, "scenario" if start == "scenario" else None)
            snk = track_sink(csv_path, config)
            for n in names:
                tb.msg_connect(chains[n], "detections", trk, "detections")
            tb.msg_connect(trk, "track", snk, "track")
            keep += [trk, snk]
    tb.run()
    for b in keep[1::2]:
        b.close()


def run_scene(spec, out_dir, methods, keep, reuse=False):
    import logging
    from gnuradio.bistatic import evaluate, scenario, simulate
    logging.getLogger("gnuradio.bistatic.evaluate").setLevel(logging.ERROR)
    folder = os.path.join(out_dir, "scenes", spec["id"])
    os.makedirs(folder, exist_ok=True)
    t0 = time.monotonic()
    sc, info, sim_kw = build_scene(spec)
    yml = os.path.join(folder, "scenario.yml")
    kept = os.path.exists(yml) and any(f.endswith(".sigmf-data") for f in os.listdir(folder))
    if not (reuse and kept):
        yml = simulate.simulate(scene=sc, out_dir=folder, **sim_kw)
    info["simulate_s"] = round(time.monotonic() - t0, 1)
    n_arrays = sum(r.num_elements > 1 for r in sc.receivers)
    # every scenario to replay: the scene's, and with 3 receivers each 2-receiver subset
    runs = [("all", yml)]
    if len(sc.receivers) == 3:
        full = scenario.read_scenario(yml)
        for sub in itertools.combinations(range(3), 2):
            rxs = [dict(full.receivers[i], recording=full.recordings[i]) for i in sub]
            name = "+".join(full.receivers[i]["name"] for i in sub)
            runs.append((name, scenario.write_scenario(os.path.join(folder, f"scenario_{name}.yml"),
                                                       rxs, full.initial_position_m)))
    truth_csv = os.path.join(folder, "truth.csv")
    truth = evaluate.read_truth(truth_csv)
    results = []
    t1 = time.monotonic()
    cases = cases_for(n_arrays, methods)

    def outputs_of(subset):
        return [(m, s, os.path.join(folder, f"track_{subset}_{m}_{s}.csv")) for m, s in cases]
    replay_subsets(runs, outputs_of)
    for subset, path in runs:
        for (m, s), (_, _, csv_path) in zip(cases, outputs_of(subset)):
            r = dict(subset=subset, method=m, start=s, track_csv=os.path.relpath(csv_path, out_dir))
            try:
                ev = evaluate.evaluate(csv_path, truth_csv)
                de = doppler_errors(csv_path, truth)
                # a track that ends early is scored on its rows; the rest counts as missing
                r.update(p50_m=ev["p50_m"], p90_m=ev["p90_m"], max_m=ev["max_m"],
                         rows=ev["count"], within_1m=float(np.mean(ev["error_m"] <= 1.0)),
                         doppler_p90_hz=float(np.percentile(de, 90)) if de.size else None)
                np.save(csv_path[:-4] + "_err.npy", ev["error_m"].astype(np.float32))
                np.save(csv_path[:-4] + "_dop.npy", de.astype(np.float32))
            except (evaluate.EvaluationError, ValueError) as e:
                r.update(error=str(e).splitlines()[0])
            results.append(r)
    info["replay_s"] = round(time.monotonic() - t1, 1)
    if not keep:
        for f in os.listdir(folder):
            if f.endswith(".sigmf-data"):
                os.remove(os.path.join(folder, f))
    info["results"] = results
    with open(os.path.join(folder, "result.json"), "w") as f:
        json.dump(info, f, indent=1)
    return info


# --------------------------------------------------------------------------
# the table
# --------------------------------------------------------------------------
def load_results(out_dir, specs):
    infos = []
    for s in specs:
        p = os.path.join(out_dir, "scenes", s["id"], "result.json")
        if os.path.exists(p):
            with open(p) as f:
                infos.append(json.load(f))
    return infos


def _pool(out_dir, entries, kind):
    arrs = [np.load(os.path.join(out_dir, e["track_csv"][:-4] + f"_{kind}.npy")) for e in entries
            if "error" not in e]
    return np.concatenate(arrs) if arrs else np.zeros(0)


def class_rows(out_dir, infos):
    """Per (class label, case) pooled statistics; the 3-receiver class also as best-2."""
    groups = {}
    for info in infos:
        for r in info["results"]:
            case = f"{r['method']}-{r['start']}"
            if r["subset"] == "all":
                groups.setdefault((info["cls"], case), []).append((info, r))
        if info["receivers"] == 3:
            by_case = {}
            for r in info["results"]:
                if r["subset"] != "all" and "error" not in r:
                    by_case.setdefault(f"{r['method']}-{r['start']}", []).append(r)
            for case, rs in by_case.items():
                best = min(rs, key=lambda r: r["p90_m"])
                groups.setdefault((info["cls"] + " best-2", case), []).append((info, best))
    rows = []
    for (cls, case), items in groups.items():
        good = [r for _, r in items if "error" not in r]
        err = _pool(out_dir, good, "err")
        dop = _pool(out_dir, good, "dop")
        worst = max(items, key=lambda ir: ir[1].get("p90_m", math.inf))
        rows.append(dict(cls=cls, case=case, scenes=len(items), failed=len(items) - len(good),
                         p50_m=float(np.percentile(err, 50)) if err.size else math.nan,
                         p90_m=float(np.percentile(err, 90)) if err.size else math.nan,
                         max_m=float(err.max()) if err.size else math.nan,
                         within_1m=float(np.mean(err <= 1.0)) if err.size else math.nan,
                         doppler_p90_hz=float(np.percentile(dop, 90)) if dop.size else math.nan,
                         worst_scene=worst[0]["id"], worst_p90_m=worst[1].get("p90_m", math.nan)))
    order = {c: i for i, c in enumerate(CLASSES)}
    rows.sort(key=lambda r: (order.get(r["cls"].split()[0], 99), r["cls"], r["case"]))
    return rows


def markdown(rows, infos, command, wall_s):
    sim = sum(i["simulate_s"] for i in infos) / 60
    rep = sum(i["replay_s"] for i in infos) / 60
    lines = [f"Command: `{command}`; {len(infos)} scenes; wall time of this invocation "
             f"{wall_s / 60:.1f} min; per scene (summed over scenes, wall in their own process): "
             f"simulation {sim:.0f} min, replay {rep:.0f} min.", "",
             "| class | case | scenes | p50 m | p90 m | max m | within 1 m | Doppler err p90 Hz "
             "| worst scene (p90 m) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fail = f" ({r['failed']} failed)" if r["failed"] else ""
        lines.append(f"| {r['cls']} | {r['case']} | {r['scenes']}{fail} | {r['p50_m']:.3f} | "
                     f"{r['p90_m']:.3f} | {r['max_m']:.2f} | {100 * r['within_1m']:.0f} % | "
                     f"{r['doppler_p90_hz']:.2f} | {r['worst_scene']} ({r['worst_p90_m']:.2f}) |")
    lines += ["", "Scenes (cond = median cond(D) over the flight):", "",
              "| scene | s | rx | M | cond | RCS dBsm | vmax m/s | hover s | near-zero | data | "
              "illuminator | phase err deg | fusion-scenario p90 m | paper-scenario p90 m | "
              "baseline-scenario p90 m |", "|" + "---|" * 15]
    for i in infos:
        p90 = {f"{r['method']}-{r['start']}": r.get("p90_m", math.nan)
               for r in i["results"] if r["subset"] == "all"}
        nz = f"{i['near_zero_rx']} {i['near_zero_s']:.1f} s" if i["near_zero_rx"] else ""
        lines.append(f"| {i['id']} | {i['duration_s']:.0f} | {i['receivers']} | {i['elements']} | "
                     f"{i['cond_median']:.1f} | {i['rcs_dbsm']} | {i['speed_max_mps']} | "
                     f"{i['hover_s']} | {nz} | {i['datatype'][:4]} | {i['illuminator'][:12]} | "
                     f"{i['max_phase_error_deg']} | "
                     + " | ".join(f"{p90.get(c, math.nan):.3f}" for c in
                                  ("fusion-scenario", "paper-scenario", "baseline-scenario")) + " |")
    return "\n".join(lines) + "\n"


def print_table(rows):
    print(f"{'class':26s} {'case':18s} {'n':>3s} {'p50 m':>7s} {'p90 m':>7s} {'max m':>7s} "
          f"{'<1 m':>5s} {'dopp90':>7s}  worst")
    for r in rows:
        print(f"{r['cls']:26s} {r['case']:18s} {r['scenes']:3d} {r['p50_m']:7.3f} {r['p90_m']:7.3f} "
              f"{r['max_m']:7.2f} {100 * r['within_1m']:4.0f}% {r['doppler_p90_hz']:7.2f}  "
              f"{r['worst_scene']} {r['worst_p90_m']:.2f}")


def plots(out_dir, rows, infos):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from gnuradio.bistatic import evaluate
    pdir = os.path.join(out_dir, "plots")
    os.makedirs(pdir, exist_ok=True)
    by_cls = {}
    for info in infos:
        by_cls.setdefault(info["cls"], []).append(info)
    for cls, items in by_cls.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        cases = sorted({f"{r['method']}-{r['start']}" for i in items for r in i["results"]})
        for case in cases:
            good = [r for i in items for r in i["results"] if r["subset"] == "all"
                    and f"{r['method']}-{r['start']}" == case and "error" not in r]
            e = np.sort(_pool(out_dir, good, "err"))
            if e.size:
                ax.semilogx(np.maximum(e, 1e-3), np.arange(1, e.size + 1) / e.size, label=case)
        ax.set(xlabel="position error (m)", ylabel="fraction of rows", title=cls)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(pdir, f"cdf_{cls}.png"), dpi=90)
        plt.close(fig)
    # the worst scenes by their worst case's p90
    def worst_p90(i):
        v = [r.get("p90_m", math.inf) for r in i["results"] if r["subset"] == "all"]
        return max(v) if v else 0
    for info in sorted(infos, key=worst_p90, reverse=True)[:8]:
        folder = os.path.join(out_dir, "scenes", info["id"])
        truth = evaluate.read_truth(os.path.join(folder, "truth.csv"))
        fig, ax = plt.subplots(figsize=(6, 5))
        ax.plot(truth["x_m"], truth["y_m"], "k-", lw=2, label="truth")
        ax.plot(truth["x_m"][0], truth["y_m"][0], "ko", mfc="none")
        for r in info["results"]:
            if r["subset"] != "all" or "error" in r:
                continue
            tr = evaluate.read_track(os.path.join(out_dir, r["track_csv"]))
            ax.plot(tr["x_m"], tr["y_m"], lw=0.8,
                    label=f"{r['method']}-{r['start']} p90 {r['p90_m']:.2f} m")
        lim = ax.axis()
        import yaml
        with open(os.path.join(folder, "scenario.yml")) as f:
            scn = yaml.safe_load(f)
        for rx in scn["receivers"]:
            ax.plot(*rx["position_m"], "b^")
            ax.annotate(rx["name"], rx["position_m"], fontsize=7)
        ax.axis(lim)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)",
               title=f"{info['id']} (cond {info['cond_median']})")
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(os.path.join(pdir, f"worst_{info['id']}.png"), dpi=90)
        plt.close(fig)


# --------------------------------------------------------------------------
def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="campaign")
    ap.add_argument("--quick", action="store_true", help="about 12 scenes (a few per class)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--classes", default="", help="comma-separated class names (default all)")
    ap.add_argument("--keep", action="store_true", help="keep the recordings")
    ap.add_argument("--reuse", action="store_true",
                    help="replay the recordings kept (--keep) by an earlier run instead of "
                         "simulating again (scenes with a result.json are still skipped)")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--one-scene", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    methods = tuple(m for m in a.methods.split(",") if m)
    bad = [m for m in methods if m not in METHODS]
    if bad:
        sys.exit(f"campaign: unknown method(s) {', '.join(bad)} (known: {', '.join(METHODS)})")
    classes = [c for c in a.classes.split(",") if c]
    bad = [c for c in classes if c not in CLASSES]
    if bad:
        sys.exit(f"campaign: unknown class(es) {', '.join(bad)} (known: {', '.join(CLASSES)})")
    specs = [s for s in scene_specs(a.quick) if not classes or s["cls"] in classes]
    out = os.path.abspath(a.out)
    if a.one_scene:
        spec = next(s for s in scene_specs(False) + scene_specs(True) if s["id"] == a.one_scene)
        run_scene(spec, out, methods, a.keep, a.reuse)
        return 0
    os.makedirs(out, exist_ok=True)
    t_start = time.monotonic()
    if not a.report_only:
        todo = [s for s in specs
                if not os.path.exists(os.path.join(out, "scenes", s["id"], "result.json"))]
        print(f"campaign: {len(specs)} scenes, {len(todo)} to run, {a.jobs} at a time, out {out}",
              flush=True)
        running, done = [], len(specs) - len(todo)
        os.makedirs(os.path.join(out, "logs"), exist_ok=True)
        try:
            while todo or running:
                while todo and len(running) < a.jobs:
                    s = todo.pop(0)
                    log = open(os.path.join(out, "logs", s["id"] + ".log"), "w")
                    cmd = [sys.executable, os.path.abspath(__file__),
                           "--out", out, "--methods", ",".join(methods), "--one-scene", s["id"]]
                    cmd += ["--keep"] if a.keep else []
                    cmd += ["--reuse"] if a.reuse else []
                    # niceness 10 (not 10 more than a niced parent): others share the CPU
                    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                            preexec_fn=lambda: os.nice(max(0, 10 - os.nice(0))))
                    running.append((s, proc, time.monotonic(), log))
                time.sleep(1.0)
                for item in list(running):
                    s, proc, t0, log = item
                    if proc.poll() is None:
                        continue
                    running.remove(item)
                    log.close()
                    done += 1
                    p = os.path.join(out, "scenes", s["id"], "result.json")
                    if proc.returncode == 0 and os.path.exists(p):
                        with open(p) as f:
                            info = json.load(f)
                        p90 = " ".join(f"{r['method']}-{r['start'][:3]}={r.get('p90_m', math.nan):.3f}"
                                       for r in info["results"] if r["subset"] == "all")
                        print(f"[{done}/{len(specs)} {(time.monotonic() - t_start) / 60:5.1f} min] "
                              f"{s['id']:22s} {time.monotonic() - t0:5.0f} s cond "
                              f"{info['cond_median']:5.1f}  p90 {p90}", flush=True)
                    else:
                        print(f"[{done}/{len(specs)}] {s['id']}: FAILED (exit {proc.returncode}), "
                              f"see {log.name}", flush=True)
        except KeyboardInterrupt:
            for s, proc, _, _ in running:
                proc.terminate()
            print("campaign: interrupted; the table covers the scenes finished so far", flush=True)
    wall = time.monotonic() - t_start
    infos = load_results(out, specs)
    if not infos:
        sys.exit("campaign: no scene results to report")
    rows = class_rows(out, infos)
    print_table(rows)
    cmd = "tests/bench/campaign.py " + " ".join(a for a in argv if a)
    md = markdown(rows, infos, cmd, wall)
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write(md)
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(dict(rows=rows, scenes=infos, wall_s=wall), f, indent=1)
    plots(out, rows, infos)
    print(f"campaign: {os.path.join(out, 'results.md')}, plots in {os.path.join(out, 'plots')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
