#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene campaign: accuracy of every tracking method on scenes drawn from classes with fixed
seeds (not hand-picked flights), per class and method.

    /usr/bin/python3 tests/bench/campaign.py [--quick] [--jobs 2] [--out DIR] [--cache DIR]
        [--methods fusion,paper,baseline,aoa] [--classes NAME,...] [--report-only] [--keep]
        [--reuse] [--debug]
    /usr/bin/python3 tests/bench/campaign.py --retrack CACHE_DIR --out DIR [--quick]
        [--classes ...] [--methods ...]

Every scene (build_scene): receivers 30-90 m apart, each with its own eNB 120-400 m away at a
random bearing; the flight box (18-30 m half-width) 25-50 m in front of them; the placement is
redrawn until the median over the flight of cond(D) is in 1.5-20 and every receiver's Doppler
sensitivity 2 cos(beta/2) / lambda (beta the bistatic angle) is at least 2 Hz per m/s
(forward-scatter placements, with the eNB beyond the flight area, have < 1 Hz per m/s: the
echo stays in the detector's 2 Hz notch at every speed), the flight never within 12 m of a
receiver or 40 m of an eNB, and arrays see it on their broadside side (15-165 deg from the
axis). The flight: legs to random waypoints of the box (>= 6 m apart) at 1-8 m/s; with
probability 0.15 a slow segment instead (0.3-1 m/s for 2-5 s, a few metres); after any leg a
hover (1-3 s) with probability 0.2; corners rounded with a 0.3-1.2 s time constant (tight
turns). RCS -10..0 dBsm; simulated at 1.92 MS/s (the real capture's rate), cf32 (odd ids)
or ci16 (even ids); the truth Doppler is the time derivative of the echo phase the simulator
applies. A slow segment is bounded in time because below ~0.5 m/s both receivers may sit in
the notch at once (|f| < 2 Hz bounds each receiver's velocity component along its bistatic
bisector to 2 Hz * lambda / (2 cos(beta/2)) >= 0.16 m/s; the two bands leave a parallelogram
of speeds up to 0.3-3 m/s at these geometries, per scene `notch_drift_mps`), where the
position is not observable from Doppler.

The classes (CLASSES; full count / --quick count):
- known-start-M1 (12/2): 2 receivers, 1 element, 15-25 s, known start.
- known-start-M4 (8/2): 2 receivers, 4-element ideal arrays (no element errors), 15-20 s.
- flight-120s (3/0): 2 receivers, 1 element, 120 s.
- near-zero-4s (8/2): a leg of 5.5-7 s at 1.5-4 m/s along one receiver's iso-range ellipse,
  so that ONE receiver stays at |f| < 0.5 Hz for >= 4 s while the other is out of the notch
  (|f| >= 2 Hz) for >= 90 % of that time; 18-22 s; even ids 1 element, odd ids 4-element
  arrays with element phase (up to 5-20 deg) and gain (up to 2 dB) errors.
- M4-phase-errors (8/2): 4-element arrays with per-element phase errors uniform in +-L,
  L uniform 5-20 deg, and gain errors up to +-2 dB; 15-20 s; cases also started from AoA.
- 3rx (6/1): 3 receivers, 1 element; also tracked with each 2-receiver subset on the same
  detections ("3rx best-2": the best subset per case and scene).
- 4rx (3/0): 4 receivers, 1 element.
- real-capture (6/1): the real LTE captures of /work/shared/data as illuminator, 1 element.
- arrays-2-8 (4/1): even ids 2-element, odd ids 8-element ideal arrays.
- multipath-clock (5/1): echo ground bounce -6..-15 dB, sampling-clock offsets +-2 ppm.
- shapes (4/2), like the independent recordings of issue 13: even ids a 16 s S-curve (one
  sine period, 5-9 m amplitude, across 36-44 m) in front of the paper-like receivers
  (scene.preset_receivers: 40 m apart, eNBs ~200 m away), odd ids a 48 s figure-eight
  (lemniscate of Gerono, 24-36 m x 16-24 m, random orientation) flown twice at a random
  placement; 1 element, known start. Its lobe tops are tight turns (radius a^2 / 4b = 1.5-5 m
  before the 0.3 s smoothing, ~8 m after in shapes-03: Doppler rates up to ~70 Hz/s).
Classes are interleaved in the run order, so that a partial run covers every class; the
quick scenes are the full campaign's first ones (same ids and seeds).

Each scene is simulated, replayed once with every (method, start) attached (the detections
are computed once per scene), scored against truth.csv, and its recordings deleted. Every
detections message the trackers got is saved with the scene's configuration, scenario and
truth in CACHE/ID.zip (--cache, default OUT/cache; detection_cache.py): --retrack CACHE_DIR
runs this build's tracker block on those messages instead (no simulation, no detectors;
seconds per scene) and makes the same table, for every cached scene (or those of --quick /
--classes); it rewrites the tracks and results in OUT each time.

Per class and case (method-start): p50/p90/max of the position error pooled over the class's
rows, the fraction of rows within 1 m, the worst scene's p90, and the p90 of the Doppler error
(the track's doppler_<rx>_hz columns against the truth's); per scene the seconds unobservable
from Doppler (observability: cond(D) > MAX_COND or every receiver's true Doppler in the
notch), and per class the default's p90 without the scenes that stay unobservable for 1 s or
more (the targets' table; the flag tells a tracker's loss from a flight nobody can follow).
Printed, written to OUT/results.md (for docs/results.md) and OUT/results.json, with plots in
OUT/plots (error CDFs per class; truth vs tracks of the worst scenes). Scenes already scored
in OUT are not run again (delete OUT/scenes/ID to redo one; rerunning the same command
continues an interrupted campaign); --report-only rebuilds the table from what is there;
--keep keeps the recordings and --reuse replays them instead of simulating again. Every scene runs in its own niced process (--jobs
at a time). The arrays are calibrated from the direct path (receiver_chain's default);
BISTATIC_CAMPAIGN_CALIBRATE=0 in the environment replays without it (before/after).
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
# the flights' slow segments and hovers (_random_legs)
SLOW_P, SLOW_MPS, SLOW_S = 0.15, (0.3, 1.0), (2.0, 5.0)
HOVER_P, HOVER_S = 0.2, (1.0, 3.0)
NOTCH_HZ = 2.0   # the detector's default min_doppler_hz: the near-zero class's other receivers
# every receiver's Doppler per m/s (2 cos(beta/2) / lambda, median over the flight) at least
# this: NOTCH_HZ at the slowest leg speed (1 m/s), i.e. a bistatic angle below ~161 deg.
# Forward-scatter placements (eNB beyond the flight area) have < 1 Hz per m/s: the echo sits
# in the notch at every speed, the receiver measures nothing.
MIN_SENSITIVITY_HZ_PER_MPS = 2.0


# --------------------------------------------------------------------------
# the classes: name -> (full count, quick count, description, parameters)
# --------------------------------------------------------------------------
CLASSES = {
    "known-start-M1": (12, 2, "known start, no array (1 element), 2 receivers",
                       dict(n_rx=2, elements=1, duration_s=(15, 25))),
    "known-start-M4": (8, 2, "known start, 4-element ideal arrays (no element errors)",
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
    "arrays-2-8": (4, 1, "2- and 8-element ideal arrays",
                   dict(n_rx=2, elements=(2, 8), duration_s=(15, 18))),
    "multipath-clock": (5, 1, "echo ground bounce (-6..-15 dB), clock offsets +-2 ppm, no array",
                        dict(n_rx=2, elements=1, duration_s=(15, 20), multipath=True)),
    "shapes": (4, 2, "like the independent recordings: a 16 s S-curve at the paper-like "
                     "geometry (even ids), a 48 s figure-eight flown twice at a random one (odd); "
                     "no array, known start",
               dict(n_rx=2, elements=1, duration_s=None, shapes=True)),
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
def _doppler_geometry(geometry, receivers, pts):
    """Medians over the flight points pts of cond(D), of each receiver's Doppler sensitivity
    |D row| = 2 cos(beta/2) / lambda (Hz per m/s, beta the bistatic angle), and, with two
    receivers, of the largest speed whose Doppler stays inside the notch (|f| < NOTCH_HZ) at
    both (m/s: the far corner of the parallelogram |D v| < NOTCH_HZ)."""
    links = [(r.illuminator_m, r.array_centre_m, r.wavelength_m) for r in receivers]
    conds, sens, drift = [], [], []
    for p in pts:
        D = geometry.doppler_matrix(p, links)
        sv = np.linalg.svd(D, compute_uv=False)
        conds.append(sv[0] / sv[-1] if sv[-1] > 0 else math.inf)
        sens.append(np.linalg.norm(D, axis=1))
        if len(links) == 2 and sv[-1] > 0:
            corners = np.linalg.solve(D, NOTCH_HZ * np.array([[1, 1, -1, -1], [1, -1, 1, -1]]))
            drift.append(np.max(np.linalg.norm(corners, axis=0)))
    return (float(np.median(conds)), np.median(sens, axis=0),
            float(np.median(drift)) if drift else None)


def _random_legs(rng, box_c, half, start, t_needed, speed=(1.0, 8.0)):
    """Waypoints, leg speeds and holds from start until t_needed seconds are flown.

    Legs to random waypoints of the flight box (>= 6 m apart) at 1-8 m/s; with probability
    SLOW_P a slow segment instead: SLOW_MPS for SLOW_S seconds (a few metres, in a random
    direction kept inside the box); after any leg, with probability HOVER_P a hover of HOVER_S.
    A slow segment is bounded in time: at 0.3-1 m/s both receivers may sit in the notch
    (|f| < 2 Hz), where the position is not observable from Doppler, and a minute of that
    is a scene no Doppler tracker can follow, not a slow segment."""
    wps, speeds, holds, t = [np.asarray(start, float)], [], [0.0], 0.0
    lo, hi = box_c - half, box_c + half
    while t < t_needed:
        if rng.random() < SLOW_P:
            v = rng.uniform(*SLOW_MPS)
            d = v * rng.uniform(*SLOW_S)
            for _ in range(50):
                a = rng.uniform(0, 2 * math.pi)
                q = wps[-1] + d * np.array([math.cos(a), math.sin(a)])
                if np.all((q > lo) & (q < hi)):
                    break
        else:
            for _ in range(50):
                q = box_c + rng.uniform(-half, half, 2)
                if np.linalg.norm(q - wps[-1]) > 6.0:
                    break
            v = rng.uniform(*speed)
        hold = rng.uniform(*HOVER_S) if rng.random() < HOVER_P else 0.0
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


def _figure_eight(rng, centre, laps=2, lap_s=24.0):
    """A figure-eight (lemniscate of Gerono, random size and orientation) flown `laps` times
    at constant speed, lap_s seconds a lap: waypoints ~1 m apart, the speed from its length."""
    a, b = rng.uniform(12, 18), rng.uniform(16, 24)
    rot = rng.uniform(0, math.pi)
    th = np.linspace(0, 2 * math.pi * laps, int(120 * laps) + 1)
    xy = np.stack([a * np.sin(th), b * np.sin(th) * np.cos(th)], axis=-1)
    c, s_ = math.cos(rot), math.sin(rot)
    wps = centre + xy @ np.array([[c, s_], [-s_, c]])
    lap_m = float(np.sum(np.linalg.norm(np.diff(wps, axis=0), axis=1))) / laps
    return list(wps), lap_m / lap_s


def _s_curve(rng, duration_s):
    """An S (one sine period, amplitude 5-9 m, across 36-44 m in x, either direction) in front
    of the paper-like receivers (preset_receivers: rx at 0 and 40 m on the x axis, eNBs ~200 m
    away), flown at constant speed in duration_s."""
    x0, span = rng.uniform(-4, 4), rng.uniform(36, 44)
    y0, amp = rng.uniform(28, 34), rng.uniform(5, 9)
    x = np.linspace(0, span, 81)
    wps = np.stack([x0 + x, y0 + amp * np.sin(2 * math.pi * x / span)], axis=-1)
    if rng.random() < 0.5:
        wps = wps[::-1]
    length = float(np.sum(np.linalg.norm(np.diff(wps, axis=0), axis=1)))
    return list(wps), length / duration_s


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
    if cls.get("shapes"):
        duration = 16.0 if k % 2 == 0 else 48.0
    else:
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
        shape = cls.get("shapes") and ("s-curve" if k % 2 == 0 else "figure-eight")
        if shape == "s-curve":
            sites = S.preset_receivers(M)
            wps, v = _s_curve(rng, duration)
            speeds, holds, turn = [v] * (len(wps) - 1), [0.0], 0.3
        elif shape == "figure-eight":
            wps, v = _figure_eight(rng, box_c, laps=2, lap_s=duration / 2)
            speeds, holds, turn = [v] * (len(wps) - 1), [0.0], 0.3
        elif cls.get("near_zero"):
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
        # (angles from the array centre, where the tracker's bearings start: links.Link.aoa_rx)
        ok = all(np.min(np.linalg.norm(pts - s.position_m, axis=1)) > 12.0 for s in sites)
        ok = ok and all(np.min(np.linalg.norm(pts - s.illuminator_m, axis=1)) > 40.0 for s in sites)
        if ok and M > 1:
            for s in sites:
                ang = geometry.angle_of_arrival_deg(pts, s.array_centre_m, s.axis_deg)
                ang = (ang + 180) % 360 - 180
                ok = ok and bool(np.all((ang > 15) & (ang < 165)))
        if not ok:
            continue
        cond, sens, drift = _doppler_geometry(geometry, sites, pts)
        if shape != "s-curve" and not (COND_RANGE[0] <= cond <= COND_RANGE[1]
                                       and np.min(sens) >= MIN_SENSITIVITY_HZ_PER_MPS):
            continue
        sc = S.Scene(receivers=sites, target=traj, duration_s=duration,
                     target_rcs_m2=10 ** (rng.uniform(-10, 0) / 10), name=spec["id"],
                     echo_multipath_db=float(rng.uniform(-15, -6)) if cls.get("multipath") else None)
        near_s = None
        if near:
            # ONE receiver near zero: its longest run at |f| < 0.5 Hz lasts >= 4 s, and in that
            # run every other receiver is out of the notch (|f| >= NOTCH_HZ) 90 % of the time
            fs = sc.truth_doppler_hz(np.arange(0, duration, 0.01))
            low = np.abs(fs[near]) < 0.5
            runs, i0 = [], 0
            for v, g in itertools.groupby(low):
                n = len(list(g))
                if v:
                    runs.append((n, i0))
                i0 += n
            n, i0 = max(runs, default=(0, 0))
            near_s = 0.01 * n
            if near_s < 4.0:
                continue
            if any(np.mean(np.abs(f[i0:i0 + n]) < NOTCH_HZ) > 0.1
                   for name, f in fs.items() if name != near):
                continue
        break
    else:
        raise RuntimeError(f"{spec['id']}: no scene met the constraints in 500 draws")
    # diagnostics: time below 1 m/s (hovers included), longest stay of all receivers at once
    # in the notch (|f| < NOTCH_HZ), where the position is not observable from Doppler
    tt = np.arange(0, duration, 0.05)
    slow_s = 0.05 * float(np.sum(np.linalg.norm(traj.velocity(tt), axis=1) < 1.0))
    fs = sc.truth_doppler_hz(tt)
    both = np.all([np.abs(f) < NOTCH_HZ for f in fs.values()], axis=0)
    all_notch_s = 0.05 * max((len(list(g)) for v, g in itertools.groupby(both) if v), default=0)
    capture = CAPTURES[k % len(CAPTURES)] if cls.get("capture") else None
    info = dict(id=spec["id"], cls=spec["cls"], seed=spec["seed"], duration_s=round(duration, 2),
                receivers=n_rx, elements=M, cond_median=round(cond, 2),
                sensitivity_hz_per_mps=[round(float(x), 2) for x in sens],
                notch_drift_mps=round(drift, 2) if drift is not None else None,
                rcs_dbsm=round(10 * math.log10(sc.target_rcs_m2), 1),
                speed_max_mps=round(float(max(speeds)), 1), hover_s=round(float(sum(holds)), 1),
                slow_s=round(slow_s, 1), all_notch_s=round(all_notch_s, 2), shape=shape or None,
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


def replay_subsets(runs, outputs_of, recorder=None):
    """replay.run for several scenarios over the same recordings (a scene's receivers and
    subsets of them): one receiver_chain per receiver of the first (full) scenario, and per
    scenario and (method, start, csv) a tracker fed by the chains of that scenario's
    receivers only, so every receiver's detections are computed once. recorder: a block
    given every receiver's detections too (detection_cache.recorder). Returns {subset: the
    ResolvedConfig its trackers took}."""
    from gnuradio import gr
    from gnuradio.bistatic import replay
    from gnuradio.bistatic.config import resolve
    from gnuradio.bistatic.receiver_chain import receiver_chain
    from gnuradio.bistatic.scenario import read_scenario
    from gnuradio.bistatic.track_sink import track_sink
    from gnuradio.bistatic.tracking.blocks import tracker
    calibrate = os.environ.get("BISTATIC_CAMPAIGN_CALIBRATE", "1") == "1"
    sinks = [recorder] if recorder is not None else []
    if len(runs) == 1:
        res = replay.run(runs[0][1], outputs_of(runs[0][0]), calibrate=calibrate,
                         detection_sinks=sinks)
        return {runs[0][0]: res.config}
    tb = gr.top_block("campaign_replay", catch_exceptions=False)
    full = read_scenario(runs[0][1])
    chains = {rx["name"]: receiver_chain(full, rx["name"], calibrate=calibrate)
              for rx in full.receivers}
    keep, configs = [], {}
    for subset, path in runs:
        scn = read_scenario(path)
        names = [rx["name"] for rx in scn.receivers]
        config = configs[subset] = resolve(scn, [chains[n] for n in names])
        for method, start, csv_path in outputs_of(subset):
            trk = tracker(config, method, "scenario" if start == "scenario" else None)
            snk = track_sink(csv_path, config)
            for n in names:
                tb.msg_connect(chains[n], "detections", trk, "detections")
            tb.msg_connect(trk, "track", snk, "track")
            keep += [trk, snk]
    for blk in sinks:
        for c in chains.values():
            tb.msg_connect(c, "detections", blk, "detections")
    tb.run()
    for b in keep[1::2]:
        b.close()
    return configs


def _subset_runs(folder, yml, n_rx):
    """[(subset, scenario path)]: the scene's, and with 3 receivers each 2-receiver subset
    (written beside it)."""
    from gnuradio.bistatic import scenario
    runs = [("all", yml)]
    if n_rx == 3:
        full = scenario.read_scenario(yml)
        for sub in itertools.combinations(range(3), 2):
            rxs = [dict(full.receivers[i], recording=full.recordings[i]) for i in sub]
            name = "+".join(full.receivers[i]["name"] for i in sub)
            runs.append((name, scenario.write_scenario(os.path.join(folder, f"scenario_{name}.yml"),
                                                       rxs, full.initial_position_m)))
    return runs


def _outputs(folder, subset, cases):
    return [(m, s, os.path.join(folder, f"track_{subset}_{m}_{s}.csv")) for m, s in cases]


# the velocity is unobservable from Doppler when the bisectors are nearly parallel (cond(D)
# above the trackers' MAX_COND: they regularise toward the previous velocity there) or when
# every receiver's echo is in the notch (only |D v| < NOTCH_HZ is known); a scene with such a
# stretch of at least UNOBSERVABLE_RUN_S seconds is flagged: no Doppler tracker can follow it
# there, only AoA or the motion model carry the state through
UNOBSERVABLE_RUN_S = 1.0


def observability(folder, config):
    """From the scene's truth.csv (positions, and the true Doppler of the path phases) and the
    geometry of its resolved configuration (config.ResolvedConfig of every receiver): the
    seconds in which the velocity is unobservable from Doppler, the longest such stretch, and
    those of cond(D) > MAX_COND alone."""
    from gnuradio.bistatic import evaluate, geometry
    from gnuradio.bistatic.tracking.links import MAX_COND
    truth = evaluate.read_truth(os.path.join(folder, "truth.csv"))
    links = [(np.asarray(r.illuminator_m, float), np.asarray(r.array_centre_m, float),
              geometry.wavelength_m(r.carrier_hz)) for r in config.receivers]
    p = np.stack([truth["x_m"], truth["y_m"]], axis=1)
    sv = np.array([np.linalg.svd(geometry.doppler_matrix(q, links), compute_uv=False) for q in p])
    ill = sv[:, 0] > MAX_COND * sv[:, -1]
    in_notch = np.all([np.abs(f) < NOTCH_HZ for f in truth["doppler_hz"].values()], axis=0)
    dt = float(np.median(np.diff(truth["time_s"])))
    bad = ill | in_notch
    run = max((len(list(g)) for v, g in itertools.groupby(bad) if v), default=0)
    return dict(unobservable_s=round(dt * float(np.sum(bad)), 2),
                unobservable_run_s=round(dt * run, 2),
                cond_over_s=round(dt * float(np.sum(ill)), 2))


def score(folder, out_dir, subsets, cases):
    """Scores every subset's and case's track CSV in folder against its truth.csv: one result
    dict per (subset, case), with the errors saved beside the CSV (_err.npy, _dop.npy)."""
    import logging
    from gnuradio.bistatic import evaluate
    logging.getLogger("gnuradio.bistatic.evaluate").setLevel(logging.ERROR)
    truth_csv = os.path.join(folder, "truth.csv")
    truth = evaluate.read_truth(truth_csv)
    results = []
    for subset in subsets:
        for (m, s), (_, _, csv_path) in zip(cases, _outputs(folder, subset, cases)):
            r = dict(subset=subset, method=m, start=s, track_csv=os.path.relpath(csv_path, out_dir))
            try:
                ev = evaluate.evaluate(csv_path, truth_csv)
                de = doppler_errors(csv_path, truth)
                # a track that ends early is scored on its rows; the rest counts as missing
                # first_m: the first row's error (a known start is known: at most a few cm)
                r.update(p50_m=ev["p50_m"], p90_m=ev["p90_m"], max_m=ev["max_m"],
                         first_m=float(ev["error_m"][0]) if ev["count"] else None,
                         rows=ev["count"], within_1m=float(np.mean(ev["error_m"] <= 1.0)),
                         doppler_p90_hz=float(np.percentile(de, 90)) if de.size else None)
                np.save(csv_path[:-4] + "_err.npy", ev["error_m"].astype(np.float32))
                np.save(csv_path[:-4] + "_dop.npy", de.astype(np.float32))
            except (evaluate.EvaluationError, ValueError) as e:
                r.update(error=str(e).splitlines()[0])
            results.append(r)
    return results


def run_scene(spec, out_dir, methods, keep, reuse=False, cache_dir=None):
    """Simulates (or with reuse, takes the kept recordings of) one scene, replays it with
    every case, writes its detection cache (cache_dir, default OUT/cache), scores it."""
    import detection_cache
    from gnuradio.bistatic import simulate
    folder = os.path.join(out_dir, "scenes", spec["id"])
    os.makedirs(folder, exist_ok=True)
    t0, c0 = time.monotonic(), time.process_time()
    sc, info, sim_kw = build_scene(spec)
    yml = os.path.join(folder, "scenario.yml")
    kept = os.path.exists(yml) and any(f.endswith(".sigmf-data") for f in os.listdir(folder))
    if not (reuse and kept):
        yml = simulate.simulate(scene=sc, out_dir=folder, **sim_kw)
    info["simulate_s"] = round(time.monotonic() - t0, 1)
    info["simulate_cpu_s"] = round(time.process_time() - c0, 1)
    n_arrays = sum(r.num_elements > 1 for r in sc.receivers)
    runs = _subset_runs(folder, yml, len(sc.receivers))
    t1, c1 = time.monotonic(), time.process_time()
    cases = cases_for(n_arrays, methods)
    rec = detection_cache.recorder(len(sc.receivers))
    configs = replay_subsets(runs, lambda subset: _outputs(folder, subset, cases), rec)
    info["replay_s"] = round(time.monotonic() - t1, 1)
    info["replay_cpu_s"] = round(time.process_time() - c1, 1)
    info["cases"] = [list(c) for c in cases]
    cache_dir = cache_dir or os.path.join(out_dir, "cache")
    os.makedirs(cache_dir, exist_ok=True)
    files = {os.path.basename(p): open(p).read() for _, p in runs}
    files["truth.csv"] = open(os.path.join(folder, "truth.csv")).read()
    detection_cache.write(os.path.join(cache_dir, spec["id"] + ".zip"),
                          detection_cache.SceneCache(dict(info), configs, files, rec.messages,
                                                     rec.receivers))
    info.update(observability(folder, configs["all"]))
    info["initial_position_sigma_m"] = configs["all"].initial_position_sigma_m
    info["results"] = score(folder, out_dir, [r for r, _ in runs], cases)
    if not keep:
        for f in os.listdir(folder):
            if f.endswith(".sigmf-data"):
                os.remove(os.path.join(folder, f))
    with open(os.path.join(folder, "result.json"), "w") as f:
        json.dump(info, f, indent=1)
    return info


def _offline_tracker_class():
    from gnuradio.bistatic.tracking.blocks import tracker

    class offline_tracker(tracker):
        """The tracker block, driven by hand: rows kept instead of published."""

        def __init__(self, *a, **kw):
            tracker.__init__(self, *a, **kw)
            self.rows_out = []

        def _publish(self, rows):
            self.rows_out += rows
    return offline_tracker


def track_cached(msgs, config, method, start):
    """The rows of the tracker block (driven by hand: _offline_tracker_class) on the recorded
    detections messages msgs of config's receivers (a cache's detections(config.names)), in
    their recorded order; start "scenario" or "aoa"."""
    trk = _offline_tracker_class()(config, method, "scenario" if start == "scenario" else None)
    for m in msgs:
        trk.handle_detections(m)
    trk.finish()
    return trk.rows_out


def retrack_scene(cache_path, out_dir, methods=None):
    """The replay's trackers on a scene's cached detections: the same tracker block (its
    configuration, decoding and finish), fed the recorded messages in their recorded order,
    rows written by the track sink's CSV writer; then scored as run_scene scores. methods:
    the cases' methods to run (default every case the scene was replayed with)."""
    import detection_cache
    from gnuradio.bistatic.track_sink import write_csv
    cache = detection_cache.read(cache_path)
    info = dict(cache.info)
    folder = os.path.join(out_dir, "scenes", info["id"])
    os.makedirs(folder, exist_ok=True)
    for name, text in cache.files.items():
        with open(os.path.join(folder, name), "w") as f:
            f.write(text)
    cases = [tuple(c) for c in info["cases"] if methods is None or c[0] in methods]
    t0, c0 = time.monotonic(), time.process_time()
    for subset, config in cache.configs.items():
        msgs = cache.detections(config.names)
        for method, start, csv_path in _outputs(folder, subset, cases):
            write_csv(csv_path, track_cached(msgs, config, method, start), config.names)
    info["retrack_s"] = round(time.monotonic() - t0, 1)
    info["retrack_cpu_s"] = round(time.process_time() - c0, 1)
    info.update(observability(folder, cache.configs["all"]))
    info["initial_position_sigma_m"] = cache.configs["all"].initial_position_sigma_m
    info["results"] = score(folder, out_dir, list(cache.configs), cases)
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


def unobservable(info):
    """Whether the scene has a stretch of UNOBSERVABLE_RUN_S or more unobservable from Doppler
    (observability); a scene scored before the diagnostic existed counts as observable."""
    return info.get("unobservable_run_s", 0.0) >= UNOBSERVABLE_RUN_S


def class_rows(out_dir, infos):
    """Per (class label, case) pooled statistics; the 3-receiver class also as best-2; a class
    with scenes flagged unobservable also over its other scenes ("observable")."""
    groups = {}
    for info in infos:
        for r in info["results"]:
            case = f"{r['method']}-{r['start']}"
            if r["subset"] == "all":
                groups.setdefault((info["cls"], case), []).append((info, r))
                if not unobservable(info):
                    groups.setdefault((info["cls"] + " observable", case), []).append((info, r))
        if info["receivers"] == 3:
            by_case = {}
            for r in info["results"]:
                if r["subset"] != "all" and "error" not in r:
                    by_case.setdefault(f"{r['method']}-{r['start']}", []).append(r)
            for case, rs in by_case.items():
                best = min(rs, key=lambda r: r["p90_m"])
                groups.setdefault((info["cls"] + " best-2", case), []).append((info, best))
    # a class's observable rows only where some of its scenes are flagged
    flagged = {i["cls"] for i in infos if unobservable(i)}
    groups = {k: v for k, v in groups.items()
              if not k[0].endswith(" observable") or k[0].split()[0] in flagged}
    rows = []
    for (cls, case), items in groups.items():
        good = [r for _, r in items if "error" not in r]
        err = _pool(out_dir, good, "err")
        dop = _pool(out_dir, good, "dop")
        worst = max(items, key=lambda ir: ir[1].get("p90_m", math.inf))
        rows.append(dict(cls=cls, case=case, scenes=len(items), failed=len(items) - len(good),
                         unobservable=sum(unobservable(i) for i, _ in items),
                         # the first row's error over the known start's sigma, worst scene
                         first_sigmas=max((r["first_m"] / i["initial_position_sigma_m"]
                                           for i, r in items if r.get("first_m") is not None
                                           and i.get("initial_position_sigma_m")), default=None),
                         p50_m=float(np.percentile(err, 50)) if err.size else math.nan,
                         p90_m=float(np.percentile(err, 90)) if err.size else math.nan,
                         max_m=float(err.max()) if err.size else math.nan,
                         within_1m=float(np.mean(err <= 1.0)) if err.size else math.nan,
                         doppler_p90_hz=float(np.percentile(dop, 90)) if dop.size else math.nan,
                         worst_scene=worst[0]["id"], worst_p90_m=worst[1].get("p90_m", math.nan)))
    order = {c: i for i, c in enumerate(CLASSES)}
    rows.sort(key=lambda r: (order.get(r["cls"].split()[0], 99), r["cls"], r["case"]))
    return rows


# issue 13's targets: class -> (case of the default method, p90 bound m, what the issue says);
# a bound None compares with the class's best 2-receiver subset instead
TARGETS = {
    "known-start-M1": ("fusion-scenario", 0.10, "known start, no array"),
    "known-start-M4": ("fusion-scenario", 0.05, "known start, 4-element arrays"),
    "flight-120s": ("fusion-scenario", 0.20, "120 s flights (no drift)"),
    "near-zero-4s": ("fusion-scenario", 0.30, "a receiver near zero Doppler for 4 s"),
    "M4-phase-errors": ("fusion-aoa", 0.50, "4-element arrays, phase errors, start from AoA"),
    "3rx": ("fusion-scenario", None, "3 receivers better than the best 2"),
    "4rx": ("fusion-scenario", 0.10, "known start, no array"),
    "real-capture": ("fusion-scenario", 0.10, "known start, no array"),
    "arrays-2-8": ("fusion-scenario", 0.10, "known start (the no-array bound)"),
    "multipath-clock": ("fusion-scenario", 0.10, "known start, no array"),
    "shapes": ("fusion-scenario", 0.10, "known start, no array"),
}
NEVER_LOSES = 1.10   # the default's p90 at most 10 % above the best of paper and baseline


def targets(rows):
    """Per class: issue 13's p90 target for the default method and whether it holds, and
    whether the default (fusion) is within NEVER_LOSES of the best of paper and baseline, per
    start. Returns markdown lines."""
    p90 = {(r["cls"], r["case"]): r["p90_m"] for r in rows}
    n_obs = {(r["cls"], r["case"]): r["scenes"] for r in rows}
    n_flagged = {(r["cls"], r["case"]): r["unobservable"] for r in rows}
    # a scene without a track drops out of the pooled errors: it fails the target
    n_failed = {(r["cls"], r["case"]): r["failed"] for r in rows}
    out = ["| class | target | default p90 m | holds | fusion vs best of paper/baseline "
           "(known start; AoA start) | never loses | default p90 m without the unobservable "
           "scenes | known start: first row's error, worst, in start sigmas |",
           "|---|---|---|---|---|---|---|---|"]
    first = {(r["cls"], r["case"]): r["first_sigmas"] for r in rows}
    for cls, (case, bound, what) in TARGETS.items():
        if (cls, case) not in p90:
            continue
        got = p90[(cls, case)]
        if bound is None:
            ref = p90.get((cls + " best-2", case), math.nan)
            target, holds = f"< best-2 {ref:.3f} m", got < ref
        else:
            target, holds = f"<= {bound} m ({what})", got <= bound
        if n_failed[(cls, case)]:
            target, holds = target + f"; {n_failed[(cls, case)]} scene(s) without a track", False
        cmp, ok = [], True
        for start, others in (("scenario", ("paper", "baseline")), ("aoa", ("paper",))):
            f = p90.get((cls, f"fusion-{start}"))
            best = [p90[(cls, f"{m}-{start}")] for m in others if (cls, f"{m}-{start}") in p90]
            if f is None or not best:
                continue
            cmp.append(f"{f:.3f} vs {min(best):.3f}")
            ok = ok and f <= NEVER_LOSES * min(best)
        obs = (cls + " observable", case)
        if obs in p90:
            obs = f"{p90[obs]:.3f} ({n_obs[obs]} of {n_obs[(cls, case)]} scenes)"
        else:
            obs = "(all flagged)" if n_flagged[(cls, case)] else "(none flagged)"
        out.append(f"| {cls} | {target} | {got:.3f} | {'yes' if holds else '**no**'} | "
                   f"{'; '.join(cmp)} | {'yes' if ok else '**no**'} | {obs} | "
                   f"{_sigmas(first.get((cls, 'fusion-scenario')))} |")
    return out


def _sigmas(x):
    return "" if x is None else f"{x:.1f}"


def _unobservable_cell(info):
    if "unobservable_s" not in info:
        return ""
    flag = "**" if unobservable(info) else ""
    return f"{flag}{info['unobservable_s']:.1f} ({info['unobservable_run_s']:.1f}){flag}"


def markdown(rows, infos, command, wall_s):
    def total(key):
        return sum(i.get(key) or 0 for i in infos) / 60
    per_cls = {}
    for i in infos:
        per_cls[i["cls"]] = per_cls.get(i["cls"], 0) + 1
    retrack = (f", retrack {total('retrack_s'):.1f} min wall / {total('retrack_cpu_s'):.1f} min CPU"
               if any("retrack_s" in i for i in infos) else "")
    lines = [f"Command: `{command}`; {len(infos)} scenes ("
             + ", ".join(f"{c} {n}" for c, n in per_cls.items())
             + f"); wall time of this invocation {wall_s / 60:.1f} min; summed over the scenes "
             f"(each in its own process): simulation {total('simulate_s'):.0f} min wall / "
             f"{total('simulate_cpu_s'):.0f} min CPU, replay {total('replay_s'):.0f} min wall / "
             f"{total('replay_cpu_s'):.0f} min CPU{retrack}.", "",
             "| class | case | scenes | p50 m | p90 m | max m | within 1 m | Doppler err p90 Hz "
             "| worst scene (p90 m) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fail = f" ({r['failed']} failed)" if r["failed"] else ""
        lines.append(f"| {r['cls']} | {r['case']} | {r['scenes']}{fail} | {r['p50_m']:.3f} | "
                     f"{r['p90_m']:.3f} | {r['max_m']:.2f} | {100 * r['within_1m']:.0f} % | "
                     f"{r['doppler_p90_hz']:.2f} | {r['worst_scene']} ({r['worst_p90_m']:.2f}) |")
    lines += ["", "Issue 13's targets (default = fusion), p90 pooled over the class:", ""]
    lines += targets(rows)
    lines += ["", f"Unobservable: seconds of the flight with cond(D) > MAX_COND or every "
              f"receiver's true Doppler in the notch (|f| < {NOTCH_HZ:g} Hz), the longest stretch "
              f"in brackets; in bold (flagged) when that stretch is {UNOBSERVABLE_RUN_S:g} s or "
              "more."]
    lines += ["", "Scenes (cond = median cond(D) over the flight):", "",
              "| scene | s | rx | M | cond | RCS dBsm | vmax m/s | hover s | near-zero | data | "
              "illuminator | phase err deg | all in notch s | unobservable s (longest) | "
              "sim s / CPU-s | replay s / CPU-s | fusion-scenario p90 m | paper-scenario p90 m | "
              "baseline-scenario p90 m |", "|" + "---|" * 19]
    for i in infos:
        p90 = {f"{r['method']}-{r['start']}": r.get("p90_m", math.nan)
               for r in i["results"] if r["subset"] == "all"}
        nz = f"{i['near_zero_rx']} {i['near_zero_s']:.1f} s" if i["near_zero_rx"] else ""
        lines.append(f"| {i['id']} | {i['duration_s']:.0f} | {i['receivers']} | {i['elements']} | "
                     f"{i['cond_median']:.1f} | {i['rcs_dbsm']} | {i['speed_max_mps']} | "
                     f"{i['hover_s']} | {nz} | {i['datatype'][:4]} | {i['illuminator'][:12]} | "
                     f"{i['max_phase_error_deg']} | {i.get('all_notch_s', '')} | "
                     f"{_unobservable_cell(i)} | "
                     f"{i['simulate_s']:.0f} / {i.get('simulate_cpu_s', math.nan):.0f} | "
                     f"{i['replay_s']:.0f} / {i.get('replay_cpu_s', math.nan):.0f} | "
                     + " | ".join(f"{p90.get(c, math.nan):.3f}" for c in
                                  ("fusion-scenario", "paper-scenario", "baseline-scenario")) + " |")
    return "\n".join(lines) + "\n"


def print_table(rows):
    print(f"{'class':26s} {'case':18s} {'n':>3s} {'p50 m':>7s} {'p90 m':>7s} {'max m':>7s} "
          f"{'<1 m':>5s} {'dopp90':>7s}  worst")
    for r in rows:
        print(f"{r['cls']:26s} {r['case']:18s} {r['scenes']:3d} {r['p50_m']:7.3f} {r['p90_m']:7.3f} "
              f"{r['max_m']:7.2f} {100 * r['within_1m']:4.0f}% {r['doppler_p90_hz']:7.2f}  "
              f"{r['worst_scene']} {r['worst_p90_m']:.2f}"
              + (f"  ({r['failed']} without a track)" if r["failed"] else ""))


def plots(out_dir, rows, infos):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from gnuradio.bistatic import evaluate
    pdir = os.path.join(out_dir, "plots")
    os.makedirs(pdir, exist_ok=True)
    for f in os.listdir(pdir):   # the worst scenes of an earlier table are not this one's
        if f.startswith("worst_") and f.endswith(".png"):
            os.remove(os.path.join(pdir, f))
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
def _expected_duration_s(spec):
    cls = CLASSES[spec["cls"]][3]
    if cls.get("shapes"):
        return 16.0 if int(spec["id"].rsplit("-", 1)[1]) % 2 == 0 else 48.0
    return sum(cls["duration_s"]) / 2


def _p90_line(info):
    return "p90 " + " ".join(f"{r['method']}-{r['start'][:3]}={r.get('p90_m', math.nan):.3f}"
                             for r in info["results"] if r["subset"] == "all")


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
    ap.add_argument("--cache", metavar="DIR",
                    help="where each replayed scene's detection cache goes (default OUT/cache)")
    ap.add_argument("--retrack", metavar="CACHE_DIR",
                    help="no simulation or replay: run the trackers of this build on the cached "
                         "detections of every scene in CACHE_DIR (all cached scenes, or those of "
                         "--quick / --classes) and make the table; always recomputes")
    ap.add_argument("--debug", action="store_true", help="show GNU Radio's debug and info log")
    ap.add_argument("--one-scene", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if not a.debug:   # Debian's gnuradio-runtime.conf logs at debug: the trackers' notes per scene
        from gnuradio import gr
        gr.logging().set_default_level(gr.log_levels.warn)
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
    cache_dir = os.path.abspath(a.cache) if a.cache else None
    if a.one_scene:
        spec = next(s for s in scene_specs(False) + scene_specs(True) if s["id"] == a.one_scene)
        run_scene(spec, out, methods, a.keep, a.reuse, cache_dir)
        return 0
    os.makedirs(out, exist_ok=True)
    t_start = time.monotonic()
    if a.retrack:
        if not os.path.isdir(a.retrack):
            sys.exit(f"campaign: --retrack {a.retrack}: no such directory")
        cached = {f[:-4] for f in os.listdir(a.retrack) if f.endswith(".zip")}
        if not (a.quick or classes):   # every cached scene, in the campaign's order
            specs = [s for s in scene_specs(False) if not classes or s["cls"] in classes]
        specs = [s for s in specs if s["id"] in cached]
        if not specs:
            sys.exit(f"campaign: --retrack {a.retrack}: no cached scene of this selection")
        print(f"campaign: retracking {len(specs)} cached scenes from {os.path.abspath(a.retrack)}",
              flush=True)
        for n, s in enumerate(specs, 1):
            try:
                info = retrack_scene(os.path.join(a.retrack, s["id"] + ".zip"), out, methods)
            except ValueError as e:
                print(f"[{n}/{len(specs)}] {s['id']}: {e}", flush=True)
                continue
            print(f"[{n}/{len(specs)} {(time.monotonic() - t_start) / 60:5.1f} min] "
                  f"{s['id']:22s} {info['retrack_cpu_s']:5.1f} CPU-s  {_p90_line(info)}",
                  flush=True)
    elif not a.report_only:
        todo = [s for s in specs
                if not os.path.exists(os.path.join(out, "scenes", s["id"], "result.json"))]
        print(f"campaign: {len(specs)} scenes, {len(todo)} to run, {a.jobs} at a time, out {out}",
              flush=True)
        running, done = [], len(specs) - len(todo)
        spent_s, flown_s = 0.0, 0.0   # wall per simulated second, for the time left
        os.makedirs(os.path.join(out, "logs"), exist_ok=True)
        try:
            while todo or running:
                while todo and len(running) < a.jobs:
                    s = todo.pop(0)
                    log = open(os.path.join(out, "logs", s["id"] + ".log"), "w")
                    cmd = [sys.executable, os.path.abspath(__file__),
                           "--out", out, "--methods", ",".join(methods), "--one-scene", s["id"]]
                    cmd += ["--keep"] if a.keep else []
                    cmd += ["--cache", cache_dir] if cache_dir else []
                    cmd += ["--reuse"] if a.reuse else []
                    cmd += ["--debug"] if a.debug else []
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
                        spent_s += time.monotonic() - t0
                        flown_s += info["duration_s"]
                        left = spent_s / flown_s * sum(_expected_duration_s(x) for x in todo) \
                            / max(a.jobs, 1)
                        print(f"[{done}/{len(specs)} {(time.monotonic() - t_start) / 60:5.1f} min, "
                              f"~{left / 60:.0f} min left] {s['id']:22s} "
                              f"{time.monotonic() - t0:5.0f} s cond {info['cond_median']:5.1f}  "
                              f"{_p90_line(info)}", flush=True)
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
    print("\n".join(targets(rows)))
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
