# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Track rows (tracking.records.TrackRow) as PMT and as the track CSV: the one place that
encodes and decodes them, and writes the CSV (evaluate.read_track reads it).

A track row: ``time_s, x_m, y_m, vx_mps, vy_mps``, the Doppler used for each
receiver (``doppler_hz``: {receiver name: Hz}), ``flags`` (tuple of str) and ``abs_time_s``.
time_s counts from time 0, the first sample of the earliest receiver; abs_time_s is the same
instant in the streams' device time (rx_time: GPS or Unix seconds, a recording's
core:datetime), time_s + the tracker's time_origin_s, and equals time_s when the streams carry
no device time.

CSV: header ``time_s,x_m,y_m,vx_mps,vy_mps,doppler_<name>_hz...,abs_time_s,flags``, one
row per line; flags joined by ``|`` (commas are the field separator). The
writer is strict (finite numbers, exactly the receivers of its header); the
reader (evaluate.read_track) is liberal where the contract allows (unknown columns are ignored
with a warning; a file without abs_time_s reads it as time_s).

Track message (tracker output, track_sink input and output): a PMT vector of
row dicts (a batch, in time order); a single row dict is accepted too. Row
dict keys: time_s, x_m, y_m, vx_mps, vy_mps (double), doppler_hz (dict
symbol -> double), flags (symbol, ``|`` separated), abs_time_s (double; absent when
unknown, then time_s).
"""

import csv
import logging
import math
import os
import threading
import weakref

import pmt
from gnuradio import gr

from .tracking.records import TrackRow

log = logging.getLogger(__name__)

BASE_COLUMNS = ("time_s", "x_m", "y_m", "vx_mps", "vy_mps")


def header(receiver_names):
    return list(BASE_COLUMNS) + [f"doppler_{n}_hz" for n in receiver_names] + \
        ["abs_time_s", "flags"]


def abs_time_s(row):
    """A row's absolute time (s): its abs_time_s, or time_s when it has none."""
    return row.time_s if row.abs_time_s is None else row.abs_time_s


# -- PMT ------------------------------------------------------------------------
def row_to_pmt(row):
    d = pmt.make_dict()
    for k in BASE_COLUMNS:
        d = pmt.dict_add(d, pmt.intern(k), pmt.from_double(float(getattr(row, k))))
    dop = pmt.make_dict()
    for n, f in row.doppler_hz.items():
        dop = pmt.dict_add(dop, pmt.intern(str(n)), pmt.from_double(float(f)))
    d = pmt.dict_add(d, pmt.intern("doppler_hz"), dop)
    d = pmt.dict_add(d, pmt.intern("flags"), pmt.intern("|".join(row.flags)))
    if row.abs_time_s is not None:
        d = pmt.dict_add(d, pmt.intern("abs_time_s"), pmt.from_double(float(row.abs_time_s)))
    return d


def rows_to_pmt(rows):
    v = pmt.make_vector(len(rows), pmt.PMT_NIL)
    for i, r in enumerate(rows):
        pmt.vector_set(v, i, row_to_pmt(r))
    return v


def row_from_pmt(d):
    if not pmt.is_dict(d):
        raise ValueError("track row is not a PMT dict")
    get = lambda k: pmt.dict_ref(d, pmt.intern(k), pmt.PMT_NIL)
    vals = {}
    for k in BASE_COLUMNS:
        v = get(k)
        if v == pmt.PMT_NIL or not pmt.is_number(v):
            raise ValueError(f"track row lacks number {k!r}")
        vals[k] = pmt.to_double(v)
    dop = {}
    dd = get("doppler_hz")
    if pmt.is_dict(dd):
        keys = pmt.dict_keys(dd)
        for i in range(pmt.length(keys)):
            k = pmt.nth(i, keys)
            dop[pmt.symbol_to_string(k)] = pmt.to_double(pmt.dict_ref(dd, k, pmt.PMT_NIL))
    fl = get("flags")
    flags = tuple(f for f in pmt.symbol_to_string(fl).split("|") if f) \
        if pmt.is_symbol(fl) and fl != pmt.PMT_NIL else ()
    at = get("abs_time_s")
    return TrackRow(doppler_hz=dop, flags=flags,
                    abs_time_s=pmt.to_double(at) if pmt.is_number(at) else None, **vals)


def rows_from_pmt(msg):
    """A track message (vector of row dicts, or one row dict) -> [TrackRow]."""
    if pmt.is_dict(msg):
        return [row_from_pmt(msg)]
    if pmt.is_vector(msg):
        return [row_from_pmt(pmt.vector_ref(msg, i)) for i in range(pmt.length(msg))]
    raise ValueError("track message is neither a row dict nor a vector of them")


# -- CSV ------------------------------------------------------------------------
def _fmt(x, what):
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"track row: {what} is not finite ({x})")
    return repr(round(x, 6)) if abs(x) < 1e12 else repr(x)


class TrackCsvWriter:
    """Strict CSV writer; ``write(rows)`` writes and flushes one batch."""

    def __init__(self, path, receiver_names):
        names = [str(n) for n in receiver_names]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"receiver names must be unique and non-empty: {names}")
        for n in names:
            if not n or any(c in n for c in ",\n\r\"|"):
                raise ValueError(f"receiver name {n!r} cannot be a CSV column")
        self.names = names
        self.path = path
        self._f = open(path, "w", newline="")
        self._w = csv.writer(self._f, lineterminator="\n")
        self._w.writerow(header(names))
        self._f.flush()
        self.rows_written = 0

    def write(self, rows):
        if self._f.closed:  # closed when a flowgraph stopped; later rows are appended
            self._f = open(self.path, "a", newline="")
            self._w = csv.writer(self._f, lineterminator="\n")
        lines = []
        for r in rows:
            if set(r.doppler_hz) != set(self.names):
                raise ValueError(f"track row receivers {sorted(r.doppler_hz)} != "
                                 f"columns {self.names}")
            flags = "|".join(str(f) for f in r.flags)
            if any(c in flags for c in ",\n\r\""):
                raise ValueError(f"track row flag {flags!r} contains a separator")
            lines.append([_fmt(getattr(r, k), k) for k in BASE_COLUMNS]
                         + [_fmt(r.doppler_hz[n], f"doppler_{n}_hz") for n in self.names]
                         + [_fmt(abs_time_s(r), "abs_time_s"), flags])
        self._w.writerows(lines)
        self._f.flush()
        self.rows_written += len(lines)

    def close(self):
        if not self._f.closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()


def write_csv(path, rows, receiver_names):
    with TrackCsvWriter(path, receiver_names) as w:
        w.write(rows)


def read_csv(path):
    """The track CSV as [TrackRow], through evaluate.read_track (the one reader: unknown
    columns warned and ignored; a malformed row is an EvaluationError naming its line)."""
    from .evaluate import read_track
    tr = read_track(path)
    names = list(tr["doppler_hz"])
    return [TrackRow(float(tr["time_s"][i]), float(tr["x_m"][i]), float(tr["y_m"][i]),
                     float(tr["vx_mps"][i]), float(tr["vy_mps"][i]),
                     {n: float(tr["doppler_hz"][n][i]) for n in names},
                     tuple(f for f in tr["flags"][i].split("|") if f),
                     float(tr["abs_time_s"][i]))
            for i in range(len(tr["time_s"]))]


# track sinks whose flowgraph is stopping: a tracker that flushes in its own stop() publishes
# after the sink's thread may have ended, so it drains these queues itself (drain_stopped_sinks)
_stopped_sinks = weakref.WeakSet()


class track_sink(gr.basic_block):
    """GR block: track messages in on ``track``; written to ``filename`` (CSV,
    flushed per batch) and republished unchanged on ``track``.

    receivers: the Doppler columns: the resolved configuration (config.resolve()) or a list of
    receiver names. filename "" : no file, only republish.


    The file is complete whenever the flowgraph ends: at the end of the streams and on
    ``tb.stop()`` the sink handles the rows still queued (a tracker's last rows, published as
    it finishes) and closes the file; rows that arrive later (a tracker still finishing, a
    restarted flowgraph) are appended.
    """

    def __init__(self, filename="track.csv", receivers=("rx1", "rx2")):
        gr.basic_block.__init__(self, name="track_sink", in_sig=None, out_sig=None)
        if receivers is None:
            raise ValueError("track_sink: no receivers (was the scenario file found?)")
        if isinstance(receivers, str):
            raise ValueError(f"track_sink: receivers must be names or the resolved configuration "
                             f"(bistatic.resolve_config({receivers!r})), not a path")
        names = receivers.names if hasattr(receivers, "names") else \
            [r["name"] if isinstance(r, dict) else str(r) for r in receivers]
        if filename:
            folder = os.path.dirname(os.path.abspath(filename))
            os.makedirs(folder, exist_ok=True)
        self.writer = TrackCsvWriter(filename, names) if filename else None
        self.rows = 0
        self.num_rejected = 0
        self._drain_lock = threading.Lock()
        self.message_port_register_in(pmt.intern("track"))
        self.message_port_register_out(pmt.intern("track"))
        self.set_msg_handler(pmt.intern("track"), self.handle_track)

    def handle_track(self, msg):
        try:
            rows = rows_from_pmt(msg)
            if self.writer is not None:
                self.writer.write(rows)
        except ValueError as e:
            self.num_rejected += 1
            log.warning("track_sink: batch rejected: %s", e)
            return
        self.rows += len(rows)
        self.message_port_pub(pmt.intern("track"), msg)

    def drain(self):
        """Handle the track messages still queued (the scheduler no longer does once the
        sink's thread has ended)."""
        port = pmt.intern("track")
        with self._drain_lock:
            while True:
                msg = self.gateway.delete_head_nowait(port)
                if msg is None:
                    break
                self.handle_track(msg)

    def start(self):
        _stopped_sinks.discard(self)
        return True

    def stop(self):
        _stopped_sinks.add(self)  # first: a tracker publishing from now on drains this queue
        self.drain()
        if self.writer is not None:
            self.writer.close()
        return True

    def close(self):
        self.drain()
        _stopped_sinks.discard(self)
        if self.writer is not None:
            self.writer.close()


def drain_stopped_sinks():
    """Write the rows published to sinks whose flowgraph has already stopped."""
    for snk in list(_stopped_sinks):
        snk.drain()
