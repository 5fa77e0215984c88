#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Compare two folders of track CSVs row by row (a refactor must not change a track).

    python3 tests/bench/compare_tracks.py BEFORE_DIR AFTER_DIR [--tol-m 1e-9] [--ignore COLUMN]

Every CSV of BEFORE_DIR must exist in AFTER_DIR with the same header, the same number of rows,
the same flags, and numbers within --tol-m (positions in m; velocities and Doppler compared
with the same tolerance). --ignore COLUMN (repeatable) leaves a column out of both files first
(e.g. abs_time_s, which files written before it existed lack). Prints one line per file and
exits non-zero on any difference.
"""

import argparse
import csv
import math
import os
import sys


def _read(path, ignore=()):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if name not in ignore]
    rows = [[r[i] for i in keep if i < len(r)] for r in rows]
    return rows[0], rows[1:]


def compare(a_path, b_path, tol, ignore=()):
    ha, ra = _read(a_path, ignore)
    hb, rb = _read(b_path, ignore)
    if ha != hb:
        return f"header differs: {ha} vs {hb}"
    if len(ra) != len(rb):
        return f"{len(ra)} rows vs {len(rb)}"
    worst, where = 0.0, None
    for i, (x, y) in enumerate(zip(ra, rb), start=2):
        for name, u, v in zip(ha, x, y):
            if name == "flags":
                if u != v:
                    return f"line {i}: flags {u!r} vs {v!r}"
                continue
            d = abs(float(u) - float(v))
            if not math.isfinite(d):
                return f"line {i}: {name} {u} vs {v}"
            if d > worst:
                worst, where = d, (i, name)
    if worst > tol:
        return f"line {where[0]}: {where[1]} differs by {worst:.3g}"
    return None if worst == 0 else f"ok (max difference {worst:.3g})"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--tol-m", type=float, default=1e-9)
    p.add_argument("--ignore", action="append", default=[], metavar="COLUMN")
    a = p.parse_args()
    names = sorted(n for n in os.listdir(a.before) if n.endswith(".csv"))
    if not names:
        sys.exit(f"compare_tracks: {a.before}: no track CSVs")
    bad = 0
    for n in names:
        other = os.path.join(a.after, n)
        if not os.path.exists(other):
            print(f"{n}: missing in {a.after}")
            bad += 1
            continue
        msg = compare(os.path.join(a.before, n), other, a.tol_m, set(a.ignore))
        if msg is None:
            print(f"{n}: identical")
        elif msg.startswith("ok"):
            print(f"{n}: {msg}")
        else:
            print(f"{n}: DIFFERS: {msg}")
            bad += 1
    print(f"{len(names) - bad} of {len(names)} tracks match")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
