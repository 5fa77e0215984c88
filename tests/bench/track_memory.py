#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Peak RSS and speed of `gr-bistatic track` on a short and a long recording (issue 10, item 4).

    /usr/bin/python3 tests/bench/track_memory.py [--long-s 600] [--short-s 48] [--dir DIR]
        [--test-modules BUILD/test_modules] [--datatype cf32_le] [--elements 1]

Simulates two receivers for --short-s seconds (`gr-bistatic simulate`, u-shape preset, the
given datatype and elements), then makes the long recordings by tiling each short data file
until --long-s seconds (the drone jumps back to its start at every tile: the detections and
rows keep coming, one per hop, which is what memory depends on; the track itself is not
evaluated), with the same metadata and the length annotation updated. Runs `gr-bistatic track`
(fusion, known start) on both scenarios as a user does, under `/usr/bin/time -f %M`, and prints

    short: <s> s of recording, peak RSS <MB> MB, <x> x real time
    long:  <s> s of recording, peak RSS <MB> MB, <x> x real time
    rss_ratio=<long / short>
    peak RSS: <short> MB (<s> s), <long> MB (<s> s), ratio <r> (issue 10: <= 1.10, <= 700 MB): met

Disk: cf32 1-element = 40 MB per receiver per second (10 minutes: 2 x 24 GB), ci16 half that
(--datatype ci16_le: 2 x 12 GB); the long folder is removed at the end unless --keep. The CPU is shared on the development machine: the speed
figure is indicative, the RSS one is not affected.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile


def run(cmd, env, cwd=None):
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    return p


def tile(src_dir, dst_dir, seconds):
    """dst_dir: src_dir's scenario with every recording tiled to `seconds`."""
    shutil.copytree(src_dir, dst_dir, ignore=shutil.ignore_patterns("*.sigmf-data", "*.csv"))
    for meta_path in sorted(os.listdir(src_dir)):
        if not meta_path.endswith(".sigmf-meta"):
            continue
        with open(os.path.join(src_dir, meta_path)) as f:
            meta = json.load(f)
        g = meta["global"]
        frame = {"cf32_le": 8, "ci16_le": 4}[g["core:datatype"]] * g["core:num_channels"]
        data = os.path.join(src_dir, meta_path.replace(".sigmf-meta", ".sigmf-data"))
        size = os.path.getsize(data)
        want = int(seconds * g["core:sample_rate"]) * frame
        with open(data, "rb") as fi, open(os.path.join(dst_dir, os.path.basename(data)), "wb") as fo:
            written = 0
            while written < want:
                n = min(size, want - written)
                os.copy_file_range(fi.fileno(), fo.fileno(), n, 0)
                written += n
        for a in meta.get("annotations", []):
            if a.get("core:label") == "recording":
                a["core:sample_count"] = want // frame
        with open(os.path.join(dst_dir, meta_path), "w") as f:
            json.dump(meta, f, indent=2)


def track(scenario, env):
    out = os.path.join(os.path.dirname(scenario), "track.csv")
    p = run(["/usr/bin/time", "-f", "peak_rss_kb=%M", sys.executable, "-m",
             "gnuradio.bistatic.cli", "track", scenario, "--out", out], env)
    rss_kb = int(re.search(r"peak_rss_kb=(\d+)", p.stderr).group(1))
    m = re.search(r"([\d.]+) s of recording in ([\d.]+) s \(([\d.]+)x real time\)", p.stdout)
    return float(m.group(1)), rss_kb / 1024, float(m.group(3))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--short-s", type=float, default=48.0)
    ap.add_argument("--long-s", type=float, default=600.0)
    ap.add_argument("--datatype", default="cf32_le", choices=("cf32_le", "ci16_le"))
    ap.add_argument("--elements", type=int, default=1)
    ap.add_argument("--dir", default=None, help="work folder (default: a new one in /tmp)")
    ap.add_argument("--test-modules", default=None,
                    help="a build tree's test_modules (default: the installed module)")
    ap.add_argument("--keep", action="store_true", help="keep the recordings")
    a = ap.parse_args()
    env = dict(os.environ)
    env.pop("VOLK_GENERIC", None)
    # as the installed gr-bistatic runs it: numpy's BLAS threads only compete with the graph's
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    if a.test_modules:
        env["PYTHONPATH"] = os.path.abspath(a.test_modules) + os.pathsep + env.get("PYTHONPATH", "")
    work = a.dir or tempfile.mkdtemp(prefix="track_memory_")
    os.makedirs(work, exist_ok=True)
    short, long_ = os.path.join(work, "short"), os.path.join(work, "long")
    try:
        if not os.path.exists(os.path.join(short, "scenario.yml")):
            os.makedirs(short, exist_ok=True)
            run([sys.executable, "-m", "gnuradio.bistatic.cli", "simulate", "--duration",
                 str(a.short_s), "--elements", str(a.elements), "--datatype", a.datatype,
                 "--out", "."], env, cwd=short)
        dur, short_rss, speed = track(os.path.join(short, "scenario.yml"), env)
        print(f"short: {dur:g} s of recording, peak RSS {short_rss:.0f} MB, {speed:.1f}x real "
              f"time", flush=True)
        shutil.rmtree(long_, ignore_errors=True)
        tile(short, long_, a.long_s)
        dur, long_rss, speed = track(os.path.join(long_, "scenario.yml"), env)
        print(f"long:  {dur:g} s of recording, peak RSS {long_rss:.0f} MB, {speed:.1f}x real time")
        print(f"rss_ratio={long_rss / short_rss:.3f}")
        print(f"peak RSS: {short_rss:.0f} MB ({a.short_s:g} s), {long_rss:.0f} MB ({a.long_s:g} s), "
              f"ratio {long_rss / short_rss:.3f} (issue 10: <= 1.10, <= 700 MB): "
              f"{'met' if long_rss / short_rss <= 1.10 and long_rss <= 700 else 'NOT met'}")
    finally:
        if not a.keep:
            shutil.rmtree(long_, ignore_errors=True)
            if not a.dir:
                shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
