#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The module's methods on recordings it did not make (independent_recordings.py): each scene
of SCENES generated, tracked with `gr-bistatic track` per method and start as a user runs it,
scored with `gr-bistatic evaluate`, its recordings deleted; prints a markdown table.

    PYTHONPATH=build/test_modules /usr/bin/python3 tests/bench/independent_check.py --out DIR
        [--scenes NAME,...]

A scene already tracked in DIR is not redone (delete DIR/NAME to redo it). Recordings are
~60 MB per second of flight and element; they are deleted after each scene."""

import argparse
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import independent_recordings  # noqa: E402

# name: (shape, duration s, elements, phase errors deg, illuminator, datatype, seed)
CAPTURE = os.path.join(independent_recordings.SHARED, "data", "f1860_s1.92_g0_1s_strong.bin")
CAPTURE_WEAK = os.path.join(independent_recordings.SHARED, "data", "f1860_s1.92_g0_1s.bin")
SCENES = {
    "s-curve-16s": ("s-curve", 16, 1, 0, "ofdm", "cf32_le", 1),
    "s-curve-16s-capture": ("s-curve", 16, 1, 0, CAPTURE, "cf32_le", 2),
    "s-curve-8s": ("s-curve", 8, 1, 0, "ofdm", "cf32_le", 6),
    "figure-eight-48s": ("figure-eight", 48, 1, 0, "ofdm", "cf32_le", 4),
    "racetrack-30s": ("racetrack", 30, 1, 0, "ofdm", "ci16_le", 3),
    "racetrack-40s-capture": ("racetrack", 40, 1, 0, CAPTURE_WEAK, "cf32_le", 7),
    "s-curve-16s-M4": ("s-curve", 16, 4, 0, "ofdm", "cf32_le", 8),
    "s-curve-16s-M4-phase15": ("s-curve", 16, 4, 15, "ofdm", "cf32_le", 5),
    # more array scenes: other shapes, seeds, phase errors and sizes (the bearing model's
    # check, not one recording's)
    "figure-eight-24s-M4": ("figure-eight", 24, 4, 0, "ofdm", "cf32_le", 9),
    "racetrack-30s-M4-phase10": ("racetrack", 30, 4, 10, "ofdm", "cf32_le", 10),
    "s-curve-16s-M2": ("s-curve", 16, 2, 0, "ofdm", "cf32_le", 11),
    # 10-14 m/s, ~17 m/s^2: Doppler rates ~150 Hz/s
    "s-curve-4s": ("s-curve", 4, 1, 0, "ofdm", "cf32_le", 1),
}


def cases(elements):
    out = [("fusion", "scenario"), ("paper", "scenario"), ("baseline", "scenario")]
    if elements > 1:
        out += [("fusion", "aoa"), ("paper", "aoa"), ("aoa", "aoa")]
    return out


def run(cmd, cwd):
    # the CLI runs in the scene's folder: a relative PYTHONPATH (build/test_modules) would
    # silently give the installed module instead of the build's
    env = dict(os.environ)
    if env.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p)
                                            for p in env["PYTHONPATH"].split(os.pathsep) if p)
    p = subprocess.run([sys.executable, "-m", "gnuradio.bistatic.cli", *cmd], cwd=cwd,
                       capture_output=True, text=True, env=env)
    if p.returncode != 0:
        return None, (p.stderr.strip().splitlines() or ["failed"])[-1]
    return p.stdout, None


def scene(out, name):
    shape, dur, M, ph, illum, dtype, seed = SCENES[name]
    folder = os.path.join(out, name)
    done = os.path.join(folder, "scores.txt")
    if os.path.exists(done):
        return open(done).read().splitlines()
    shutil.rmtree(folder, ignore_errors=True)
    independent_recordings.make(folder, shape, dur, M, ph, illum, dtype, seed)
    lines = []
    for method, start in cases(M):
        csv = f"track_{method}_{start}.csv"
        _, err = run(["track", "scenario.yml", "--method", method, "--start", start,
                      "--out", csv], folder)
        if err is None:
            text, err = run(["evaluate", "--track", csv, "--truth", "truth.csv"], folder)
        p90 = text.split("p90=")[1].split()[0] if err is None else f"({err})"
        lines.append(f"{method}-{start} {p90}")
        print(f"independent_check: {name} {method}-{start} p90 {p90} m", file=sys.stderr)
    for f in os.listdir(folder):
        if f.endswith(".sigmf-data"):
            os.remove(os.path.join(folder, f))
    with open(done, "w") as f:
        f.write("\n".join(lines) + "\n")
    return lines


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--scenes", default=",".join(SCENES))
    a = ap.parse_args(argv)
    names = a.scenes.split(",")
    unknown = [n for n in names if n not in SCENES]
    if unknown:
        sys.exit(f"independent_check: unknown scene(s) {', '.join(unknown)}; "
                 f"known: {', '.join(SCENES)}")
    heads = [f"{m}-{s}" for m, s in cases(4)]
    print("| scene | " + " | ".join(heads) + " |")
    print("|---|" + "---|" * len(heads))
    for n in names:
        got = dict(line.split(" ", 1) for line in scene(a.out, n))
        print(f"| {n} | " + " | ".join(got.get(h, "") for h in heads) + " |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
