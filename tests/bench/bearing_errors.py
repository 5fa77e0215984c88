#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The bearing error of every array, hop by hop, against the truth (truth.csv positions, the
scenario's receiver position and axis): bias, scatter, its dependence on the angle (a constant
angle offset or a cos(theta) offset), its correlation time, its dependence on SNR and range,
and the noise aoa.BearingNoiseMonitor measures on the snapshots against the hop-to-hop scatter.

    PYTHONPATH=build/test_modules /usr/bin/python3 tests/bench/bearing_errors.py CACHE.zip...
        [--cache-from FOLDER --cache-out CACHE.zip]   # a recorded scene's folder -> cache

The echo's detection per hop is the one nearest the truth's Doppler (within 2 Hz); its
snapshot's angle (the links' estimator, the tracker's) is compared with
aoa.true_angle_from_axis_deg of the truth position at the detection's time, seen from the
array centre (links.Link.aoa_rx: what the tracker's bearings are rays from; from element 0 a
4-element array reads 0.1-0.15 deg off at 40-50 m, the wavefront's curvature)."""

import argparse
import math
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def make_cache(folder, out):
    """Replay a recorded scene's folder (scenario.yml, truth.csv, recordings) once, recording
    its detections as a campaign cache (known-start cases fusion/paper/baseline; with two or
    more arrays also fusion/paper/aoa from AoA)."""
    import campaign
    import detection_cache
    yml = os.path.join(folder, "scenario.yml")
    from gnuradio.bistatic.scenario import read_scenario
    from gnuradio.bistatic.tracking.links import make_links
    receivers = read_scenario(yml).receivers
    n_rx = len(receivers)
    cases = [("fusion", "scenario"), ("paper", "scenario"), ("baseline", "scenario")]
    # an array is what the tracker builds an AoA estimator for (as engine.Tracker counts them)
    if sum(l.estimator is not None for l in make_links(receivers)) >= 2:
        cases += [("fusion", "aoa"), ("paper", "aoa"), ("aoa", "aoa")]
    rec = detection_cache.recorder(n_rx)
    tmp = tempfile.mkdtemp()
    configs = campaign.replay_subsets([("all", yml)],
                                      lambda s: campaign._outputs(tmp, s, cases), rec)
    info = {"id": os.path.basename(os.path.normpath(folder)), "class": "independent",
            "cases": [list(c) for c in cases]}
    files = {"scenario.yml": open(yml).read(),
             "truth.csv": open(os.path.join(folder, "truth.csv")).read()}
    detection_cache.write(out, detection_cache.SceneCache(info, configs, files, rec.messages,
                                                          rec.receivers))


def measure(cache_path, window_s=None):
    """Per array receiver: dict of arrays t, th_t (true angle), th_m (measured), snr, rr and rt
    (range to the receiver and to the eNB, m), cal (calibrated), top (the strongest peak),
    sig (aoa.BearingNoiseMonitor's sigma at the hop's angle, deg; NaN until it has enough
    hops)."""
    import detection_cache
    from gnuradio.bistatic import detection, evaluate
    from gnuradio.bistatic.tracking import aoa
    from gnuradio.bistatic.tracking.links import make_links
    cache = detection_cache.read(cache_path)
    config = cache.configs["all"]
    with tempfile.TemporaryDirectory() as tmp:
        p = os.path.join(tmp, "truth.csv")
        with open(p, "w") as f:
            f.write(cache.files["truth.csv"])
        truth = evaluate.read_truth(p)
    links = make_links([r.as_dict() for r in config.receivers])
    out = {}
    for l in links:
        if l.estimator is None:
            continue
        rows = []
        monitor = aoa.BearingNoiseMonitor(l.estimator)
        for msg in cache.detections([l.name]):
            det = detection.from_pmt(msg)
            if not det.valid or not det.count:
                continue
            t = det.time_s
            ft = np.interp(t, truth["time_s"], truth["doppler_hz"][l.name])
            k = int(np.argmin(np.abs(det.doppler_hz - ft)))
            if abs(det.doppler_hz[k] - ft) > 2.0:
                continue
            x, y = evaluate.truth_at(truth, np.array([t]))
            pt = np.array([float(x[0]), float(y[0])])
            th_t = float(aoa.true_angle_from_axis_deg(pt, l.aoa_rx, l.axis_deg))
            th_m = l.estimator.estimate(det.snapshots[k])
            monitor.push(det.snapshots[k], th_m)
            sig = monitor.sigma_deg(det.snapshots[k], th_m) / max(math.sin(math.radians(th_m)),
                                                                   1e-3)
            top = int(np.argmax(det.magnitude)) == k
            rows.append((t, th_t, th_m, float(det.snr_db[k]), float(np.linalg.norm(pt - l.aoa_rx)),
                         float(np.linalg.norm(pt - l.tx)),
                         1.0 if det.array_calibrated else 0.0, 1.0 if top else 0.0, sig))
        a = np.array(rows)
        out[l.name] = dict(t=a[:, 0], th_t=a[:, 1], th_m=a[:, 2], snr=a[:, 3], rr=a[:, 4],
                           rt=a[:, 5], cal=a[:, 6], top=a[:, 7], sig=a[:, 8])
    return out


def retrack(cache_path, overrides, methods=("fusion", "paper", "baseline"), start="scenario"):
    """p90 (m) per method of the known-start (or AoA-start) track of a cache, with the tracker
    overrides given ({parameter: value})."""
    import campaign
    import detection_cache
    from gnuradio.bistatic import evaluate
    from gnuradio.bistatic.track_sink import write_csv
    cache = detection_cache.read(cache_path)
    config = cache.configs["all"]
    config.overrides = {**config.overrides,
                        "tracker": {**config.overrides.get("tracker", {}), **overrides}}
    msgs = cache.detections(config.names)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        truth = os.path.join(tmp, "truth.csv")
        with open(truth, "w") as f:
            f.write(cache.files["truth.csv"])
        for m in methods:
            csv = os.path.join(tmp, f"{m}.csv")
            write_csv(csv, campaign.track_cached(msgs, config, m, start), config.names)
            out[m] = evaluate.evaluate(csv, truth)["p90_m"]
    return out


def corr_time_s(t, e):
    """The lag (s) where the autocorrelation of e (detrended) first falls below 1/e."""
    e = e - e.mean()
    if e.std() == 0 or len(e) < 10:
        return math.nan
    dt = float(np.median(np.diff(t)))
    n = len(e)
    ac = np.correlate(e, e, "full")[n - 1:] / (e.var() * np.arange(n, 0, -1))
    below = np.nonzero(ac < 1 / math.e)[0]
    return float(below[0] * dt) if len(below) else float(n * dt)


def summary(name, d):
    th_t, th_m = d["th_t"], d["th_m"]
    e = th_m - th_t
    ok = np.isfinite(e)
    t, e, th_t, th_m = d["t"][ok], e[ok], th_t[ok], th_m[ok]
    dc = np.cos(np.radians(th_m)) - np.cos(np.radians(th_t))
    s = np.sin(np.radians(th_t))
    # constant angle offset vs constant cos offset: residual rms of each one-parameter model
    r_ang = e - e.mean()
    c = float(np.mean(dc))
    r_cos = e - np.degrees(-c / s)
    # the rest after the cos offset: its correlation time; SNR dependence
    snr = d["snr"][ok]
    lo = snr < np.median(snr)
    first = t < t[0] + 3.0
    sig = d["sig"][ok]
    sig_rms = np.sqrt(np.nanmean(sig ** 2)) if np.any(np.isfinite(sig)) else math.nan
    return (f"{name}: n={len(e)} calibrated={d['cal'][ok].mean():.2f} top={d['top'][ok].mean():.2f} "
            f"theta {th_t.min():.0f}-{th_t.max():.0f} deg, range {d['rr'].min():.0f}-"
            f"{d['rr'].max():.0f} m\n"
            f"  err mean {e.mean():+.3f} deg, std {e.std():.3f}, p90|e| {np.percentile(abs(e), 90):.3f};"
            f" first 3 s mean {e[first].mean():+.3f}\n"
            f"  const-angle model resid rms {r_ang.std():.3f}; cos-offset {c:+.5f} "
            f"({math.degrees(c):+.3f} deg at 90) resid rms {np.sqrt(np.mean(r_cos ** 2)):.3f}\n"
            f"  corr time of resid {corr_time_s(t, r_cos):.2f} s (raw err {corr_time_s(t, e):.2f} s);"
            f" hop-to-hop diff std/sqrt2 {np.std(np.diff(r_cos)) / math.sqrt(2):.3f},"
            f" BearingNoiseMonitor rms {sig_rms:.3f}\n"
            f"  SNR median {np.median(snr):.1f} dB: resid std low-SNR {r_cos[lo].std():.3f}, "
            f"high-SNR {r_cos[~lo].std():.3f}; corr(|resid|, range) "
            f"{np.corrcoef(abs(r_cos), d['rr'][ok])[0, 1]:+.2f}")


def _value(v):
    try:
        return float(v)
    except ValueError:
        return v


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("caches", nargs="*")
    ap.add_argument("--cache-from")
    ap.add_argument("--cache-out")
    ap.add_argument("--dump", help="write per-hop rows to this npz")
    ap.add_argument("--retrack", action="append", default=[],
                    help="KEY=VALUE,... tracker overrides; p90 per method (repeatable)")
    ap.add_argument("--start", default="scenario")
    ap.add_argument("--methods", default="fusion,paper,baseline")
    a = ap.parse_args(argv)
    if a.cache_from:
        make_cache(a.cache_from, a.cache_out)
        a.caches.append(a.cache_out)
    if a.retrack:
        import logging
        logging.disable(logging.WARNING)
        for c in a.caches:
            for spec in a.retrack:
                ov = {k: _value(v) for k, v in (kv.split("=") for kv in spec.split(",")
                      if kv and kv != "default")}
                r = retrack(c, ov, a.methods.split(","), a.start)
                print(f"{os.path.basename(c)} {spec or 'default'}: "
                      + " ".join(f"{m} {v:.3f}" for m, v in r.items()), flush=True)
        return
    dump = {}
    for c in a.caches:
        print(f"## {os.path.basename(c)}")
        for name, d in measure(c).items():
            print(summary(name, d))
            for k, v in d.items():
                dump[f"{os.path.basename(c)}:{name}:{k}"] = v
    if a.dump:
        np.savez(a.dump, **dump)


if __name__ == "__main__":
    main(sys.argv[1:])
