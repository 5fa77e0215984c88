# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Position error of a track against the ground truth.

Track CSV (written by the track sink): ``time_s,x_m,y_m,vx_mps,vy_mps,``
then ``doppler_<receiver>_hz`` per receiver, then ``abs_time_s`` and ``flags``. Only ``time_s``,
``x_m`` and ``y_m`` are required; other known columns are read when present,
unknown columns are ignored with one warning per file.

Truth CSV (written by the simulator): ``time_s,x_m,y_m``, then (optional)
``doppler_<receiver>_hz`` per receiver (the echo's Doppler from the scene's
path phases), every 10 ms.

The truth is interpolated linearly at the track times (10 ms spacing and a
drone's speed keep that interpolation error at the mm level); track rows
outside the truth's time span are not scored, and counted.

Every problem with the input raises :class:`EvaluationError`, whose message is
one line naming the file and the problem.
"""

import csv
import logging
import math
import os
import re

import numpy as np

log = logging.getLogger(__name__)

TRACK_REQUIRED = ("time_s", "x_m", "y_m")
TRACK_OPTIONAL = ("vx_mps", "vy_mps", "abs_time_s", "flags")
TRUTH_REQUIRED = ("time_s", "x_m", "y_m")
_DOPPLER_COLUMN = re.compile(r"^doppler_(.+)_hz$")
# Slack on the truth span: the two files are written with different roundings.
_SPAN_SLACK_S = 1e-6


class EvaluationError(ValueError):
    """Bad track or truth input; the message is one line naming the file."""


def _read_table(path, what):
    """Header and rows of a CSV file, as strings; raises EvaluationError."""
    if not os.path.exists(path):
        raise EvaluationError(f"{path}: {what} file not found")
    if os.path.isdir(path):
        raise EvaluationError(f"{path}: {what} path is a directory, not a CSV file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise EvaluationError(f"{path}: cannot read {what} file: {e}") from None
    if not rows:
        raise EvaluationError(f"{path}: {what} file is empty")
    header = [c.strip() for c in rows[0]]
    if len(rows) < 2:
        raise EvaluationError(f"{path}: {what} file has a header but no rows")
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise EvaluationError(
                f"{path}: line {i} has {len(r)} fields, the header has {len(header)}")
    return header, rows[1:]


def _float_column(path, header, rows, name, allow_nan=False):
    j = header.index(name)
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        s = r[j].strip()
        try:
            v = float(s) if s else math.nan
        except ValueError:
            raise EvaluationError(
                f"{path}: line {i + 2}: column {name} is not a number: {s!r}") from None
        if not allow_nan and not math.isfinite(v):
            raise EvaluationError(f"{path}: line {i + 2}: column {name} is {s or 'empty'}"
                                  " (NaN/Inf rows cannot be scored)")
        out[i] = v
    return out


def _check_columns(path, header, required, what):
    missing = [c for c in required if c not in header]
    if missing:
        raise EvaluationError(
            f"{path}: {what} file lacks column(s) {', '.join(missing)}"
            f" (header: {','.join(header)})")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise EvaluationError(f"{path}: duplicate column(s) {', '.join(dup)}")


def _check_time(path, t, strict):
    d = np.diff(t)
    bad = np.nonzero(d <= 0 if strict else d < 0)[0]
    if bad.size:
        i = bad[0]
        raise EvaluationError(
            f"{path}: time goes {'backwards' if d[i] < 0 else 'nowhere'} at line {i + 3}"
            f" ({t[i]:.6g} s then {t[i + 1]:.6g} s); time_s must increase")


def read_track(path):
    """Read a track CSV.

    Returns a dict: ``time_s``, ``x_m``, ``y_m`` (float arrays, finite),
    ``vx_mps``, ``vy_mps`` (arrays, NaN when the column is absent), ``abs_time_s`` (array;
    time_s when the column is absent: a file written before it existed),
    ``doppler_hz`` ({receiver: array}, NaN where empty), ``flags`` (list of str).
    """
    header, rows = _read_table(path, "track")
    _check_columns(path, header, TRACK_REQUIRED, "track")
    doppler_cols = {c: _DOPPLER_COLUMN.match(c).group(1)
                    for c in header if _DOPPLER_COLUMN.match(c)}
    unknown = [c for c in header
               if c not in TRACK_REQUIRED + TRACK_OPTIONAL and c not in doppler_cols]
    if unknown:
        log.warning("%s: ignoring unknown track column(s) %s", path, ", ".join(unknown))
    track = {name: _float_column(path, header, rows, name) for name in TRACK_REQUIRED}
    n = len(rows)
    for name in ("vx_mps", "vy_mps"):
        track[name] = (_float_column(path, header, rows, name, allow_nan=True)
                       if name in header else np.full(n, math.nan))
    track["abs_time_s"] = (_float_column(path, header, rows, "abs_time_s")
                           if "abs_time_s" in header else track["time_s"].copy())
    track["doppler_hz"] = {rx: _float_column(path, header, rows, c, allow_nan=True)
                           for c, rx in doppler_cols.items()}
    if "flags" in header:
        j = header.index("flags")
        track["flags"] = [r[j].strip() for r in rows]
    else:
        track["flags"] = [""] * n
    _check_time(path, track["time_s"], strict=False)
    return track


def read_truth(path):
    """Read a truth CSV; returns a dict of arrays ``time_s``, ``x_m``, ``y_m`` and
    ``doppler_hz`` ({receiver: array}, empty when the file has no Doppler columns)."""
    header, rows = _read_table(path, "truth")
    _check_columns(path, header, TRUTH_REQUIRED, "truth")
    doppler_cols = {c: _DOPPLER_COLUMN.match(c).group(1)
                    for c in header if _DOPPLER_COLUMN.match(c)}
    unknown = [c for c in header if c not in TRUTH_REQUIRED and c not in doppler_cols]
    if unknown:
        log.warning("%s: ignoring unknown truth column(s) %s", path, ", ".join(unknown))
    truth = {name: _float_column(path, header, rows, name) for name in TRUTH_REQUIRED}
    truth["doppler_hz"] = {rx: _float_column(path, header, rows, c)
                           for c, rx in doppler_cols.items()}
    _check_time(path, truth["time_s"], strict=True)
    return truth


def truth_at(truth, time_s):
    """Truth positions linearly interpolated at time_s (inside the truth's span)."""
    return (np.interp(time_s, truth["time_s"], truth["x_m"]),
            np.interp(time_s, truth["time_s"], truth["y_m"]))


def error_stats(error_m):
    """p50, p90, max, RMSE, mean and count of position errors (metres)."""
    e = np.asarray(error_m, dtype=float)
    if e.size == 0:
        raise ValueError("no errors to summarise")
    return {
        "count": int(e.size),
        "p50_m": float(np.percentile(e, 50)),
        "p90_m": float(np.percentile(e, 90)),
        "max_m": float(np.max(e)),
        "rmse_m": float(np.sqrt(np.mean(e * e))),
        "mean_m": float(np.mean(e)),
    }


def evaluate(track_csv, truth_csv):
    """Score a track against the truth.

    Returns a dict with ``count``, ``p50_m``, ``p90_m``, ``max_m``, ``rmse_m``,
    ``mean_m`` (over the scored rows), ``skipped`` (track rows outside the
    truth's time span), the per-row arrays ``time_s``, ``error_m``, ``x_m``,
    ``y_m``, ``truth_x_m``, ``truth_y_m``, and the two paths.
    Raises EvaluationError on bad input.
    """
    track = read_track(track_csv)
    truth = read_truth(truth_csv)
    t = track["time_s"]
    t0, t1 = truth["time_s"][0], truth["time_s"][-1]
    inside = (t >= t0 - _SPAN_SLACK_S) & (t <= t1 + _SPAN_SLACK_S)
    if not np.any(inside):
        raise EvaluationError(
            f"{track_csv}: no track time inside the truth's span {t0:.6g}..{t1:.6g} s"
            f" of {truth_csv} (track covers {t[0]:.6g}..{t[-1]:.6g} s)")
    skipped = int(np.count_nonzero(~inside))
    if skipped:
        log.warning("%s: %d of %d rows outside the truth's time span, not scored",
                    track_csv, skipped, t.size)
    ts = np.clip(t[inside], t0, t1)
    tx, ty = truth_at(truth, ts)
    x, y = track["x_m"][inside], track["y_m"][inside]
    err = np.hypot(x - tx, y - ty)
    result = error_stats(err)
    result.update({
        "skipped": skipped,
        "time_s": ts, "error_m": err, "x_m": x, "y_m": y,
        "truth_x_m": tx, "truth_y_m": ty,
        "track_csv": str(track_csv), "truth_csv": str(truth_csv),
    })
    return result


def summary_line(result):
    """One line: p50/p90/max/RMSE and count."""
    return (f"p50 {result['p50_m']:.3f} m, p90 {result['p90_m']:.3f} m, "
            f"max {result['max_m']:.3f} m, RMSE {result['rmse_m']:.3f} m "
            f"over {result['count']} rows")
