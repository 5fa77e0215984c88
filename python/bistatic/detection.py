# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The detection message: the one place that reads and writes it.

The CAF detector (C++) emits one PMT dict per hop on its ``detections`` port.
Everything in Python reads it through :func:`from_pmt`; tests and Python
producers build it with :func:`to_pmt`. Keys (all present in what the C++ block
emits; a reader tolerates missing optional ones and ignores unknown ones):

==================== =========== ==================================================
key                  PMT type    meaning
==================== =========== ==================================================
receiver             symbol      receiver name (block parameter)
time_s               double      time of the CAF window centre, s (rx_time based
                                 when the stream carries rx_time, else sample count
                                 / rate from the stream start)
hop_index            uint64      hop counter since the stream start
valid                bool        False: window spans a gap, non-finite, all-zero or
                                 burst samples, or is still filling; no detections
flags                symbol      comma separated: gap, nonfinite, zero, burst, warmup;
                                 "eos" alone marks the end of a recording (the stream
                                 tag "eos" reached the detector): no more messages
doppler_hz           f64vector   detected Doppler of each detection (refined)
magnitude            f64vector   |R| at each detection (linear)
threshold            f64vector   adaptive threshold beta at each detection
snr_db               f64vector   |R|^2 over the median |R|^2 of the span, dB
delay_samples        s32vector   delay bin of each detection
baseline_doppler_hz  double      highest |R| in the span (refined); NaN if invalid
baseline_magnitude   double      its |R|
num_elements         uint64      M, surveillance elements
snapshots            c32vector   per detection, the complex CAF of every element
                                 at the detection cell: row-major [detection][M]
array_calibrated     bool        optional, added by calibration.direct_path_calibrator:
                                 True: snapshots divided by the element gains of a
                                 valid calibration; False: not calibrated (snapshots
                                 as measured, bearings to be down-weighted); absent:
                                 no calibrator
==================== =========== ==================================================
"""

import logging
import math

import numpy as np
import pmt

from .tracking.records import Detections  # noqa: F401 (the message's record)

log = logging.getLogger(__name__)

_KNOWN_KEYS = {
    "receiver", "time_s", "hop_index", "valid", "flags", "doppler_hz", "magnitude",
    "threshold", "snr_db", "delay_samples", "baseline_doppler_hz",
    "baseline_magnitude", "num_elements", "snapshots",
}
# keys a block after the detector adds (calibration.direct_path_calibrator)
_ADDED_KEYS = {"array_calibrated"}
_warned_keys = set()
_KEY_SYMBOLS = {k: pmt.intern(k) for k in sorted(_KNOWN_KEYS | _ADDED_KEYS)}
_MISSING = pmt.intern("detection.py: no such key")


def from_pmt(msg):
    """Decode a detections PMT dict; raises ValueError with a one-line reason."""
    if not pmt.is_dict(msg):
        raise ValueError("detections message is not a PMT dict")
    # the known keys looked up with interned symbols (C++ walks), the pairs walked in Python
    # only when the dict holds keys we do not know: the tracker decodes every hop of every
    # receiver (a Python walk over all pairs was 100 us of a hop's message, this ~40)
    items = {}
    for k, sym in _KEY_SYMBOLS.items():
        v = pmt.dict_ref(msg, sym, _MISSING)
        if v is not _MISSING and not pmt.eq(v, _MISSING):
            items[k] = v
    if pmt.length(msg) > len(items):
        it = pmt.dict_items(msg)
        while pmt.is_pair(it):
            k = pmt.symbol_to_string(pmt.car(pmt.car(it)))
            if k not in items and k not in _warned_keys:
                log.warning("detections: ignoring unknown key %r", k)
                _warned_keys.add(k)
            it = pmt.cdr(it)

    def num(key, to, default):  # typed accessor: pmt.to_python dispatches in Python
        v = items.get(key)
        return default if v is None else to(v)

    def vec(key, conv, dtype):
        v = items.get(key)
        if v is None or pmt.is_null(v):
            return np.zeros(0, dtype=dtype)
        return np.asarray(conv(v), dtype=dtype)

    if "receiver" not in items or "time_s" not in items:
        raise ValueError("detections message lacks 'receiver' or 'time_s'")
    doppler = vec("doppler_hz", pmt.f64vector_elements, np.float64)
    n = len(doppler)
    m = int(num("num_elements", pmt.to_python, 1)) or 1
    snaps = vec("snapshots", pmt.c32vector_elements, np.complex64)
    if snaps.size != n * m:
        snaps = np.full((n, m), np.nan, dtype=np.complex64) if n else np.zeros((0, m), np.complex64)
    flags = items.get("flags")
    flags = "" if flags is None else str(pmt.to_python(flags))
    cal = items.get("array_calibrated")
    return Detections(
        receiver=str(pmt.to_python(items["receiver"])),
        time_s=float(num("time_s", pmt.to_double, math.nan)),
        hop_index=int(num("hop_index", pmt.to_python, 0)),
        valid=bool(num("valid", pmt.to_bool, True)),
        flags=tuple(f for f in flags.split(",") if f),
        doppler_hz=doppler,
        magnitude=vec("magnitude", pmt.f64vector_elements, np.float64),
        threshold=vec("threshold", pmt.f64vector_elements, np.float64),
        snr_db=vec("snr_db", pmt.f64vector_elements, np.float64),
        delay_samples=vec("delay_samples", pmt.s32vector_elements, np.int32),
        baseline_doppler_hz=float(num("baseline_doppler_hz", pmt.to_double, math.nan)),
        baseline_magnitude=float(num("baseline_magnitude", pmt.to_double, 0.0)),
        snapshots=snaps.reshape(n, m),
        array_calibrated=None if cal is None else bool(pmt.to_bool(cal)),
    )


def to_pmt(det):
    """Encode a :class:`Detections` as the detector does (strict: checks shapes)."""
    n = len(det.doppler_hz)
    snaps = np.asarray(det.snapshots, dtype=np.complex64)
    if snaps.ndim != 2 or snaps.shape[0] != n:
        raise ValueError("snapshots must be [detections][elements]")
    for name in ("magnitude", "threshold", "snr_db"):
        if len(getattr(det, name)) != n:
            raise ValueError(f"{name} must have one value per detection")
    d = pmt.make_dict()
    put = lambda k, v: pmt.dict_add(d, pmt.intern(k), v)
    d = put("receiver", pmt.intern(det.receiver))
    d = put("time_s", pmt.from_double(float(det.time_s)))
    d = put("hop_index", pmt.from_uint64(int(det.hop_index)))
    d = put("valid", pmt.from_bool(bool(det.valid)))
    d = put("flags", pmt.intern(",".join(det.flags)))
    d = put("doppler_hz", pmt.init_f64vector(n, [float(x) for x in det.doppler_hz]))
    d = put("magnitude", pmt.init_f64vector(n, [float(x) for x in det.magnitude]))
    d = put("threshold", pmt.init_f64vector(n, [float(x) for x in det.threshold]))
    d = put("snr_db", pmt.init_f64vector(n, [float(x) for x in det.snr_db]))
    delays = list(det.delay_samples) if len(det.delay_samples) == n else [0] * n
    d = put("delay_samples", pmt.init_s32vector(n, [int(x) for x in delays]))
    d = put("baseline_doppler_hz", pmt.from_double(float(det.baseline_doppler_hz)))
    d = put("baseline_magnitude", pmt.from_double(float(det.baseline_magnitude)))
    d = put("num_elements", pmt.from_uint64(snaps.shape[1]))
    d = put("snapshots", pmt.init_c32vector(snaps.size, [complex(x) for x in snaps.ravel()]))
    if det.array_calibrated is not None:
        d = put("array_calibrated", pmt.from_bool(bool(det.array_calibrated)))
    return d
