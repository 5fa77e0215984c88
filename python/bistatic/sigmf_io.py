# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""SigMF recordings of a receiver: reader, writer, and the GR blocks on them.

The contract (issue 4): NAME.sigmf-meta + NAME.sigmf-data; core:datatype
cf32_le or ci16_le (ci16 values are scaled by 1/32768 on read and by 32768 on
write, clipped); core:sample_rate; core:num_channels = 1 + M interleaved per
sample (channel 0 the reference, 1..M the surveillance elements);
captures[0]["core:frequency"] the carrier in Hz (later captures may not retune);
captures[0]["core:datetime"], when present, the UTC time of the first sample (the source
tags it as rx_time, the writer writes it from the first rx_time tag).
The writer also records the length as one annotation (core:sample_start 0,
core:sample_count N, label "recording"): a data file shorter than that is
reported as truncated. Metadata is read liberally (plain JSON, only what we
need is required) and written strictly (validated by the sigmf package).

sigmf_source: GR source (metadata checked here, samples streamed by the C++
recording_source), 1 + M complex outputs, the "eos" tag (PMT_T) on the last item
of every output. sigmf_sink: GR sink, writes the channels
interleaved; metadata written at construction (no length yet) and completed
at "eos" and by close().
"""

import json
import logging
import math
import os
import warnings

import numpy as np

log = logging.getLogger(__name__)

DATATYPES = {"cf32_le": 8, "ci16_le": 4}   # bytes per complex sample (one channel)
CI16_SCALE = 32768.0
RECORDER = "gr-bistatic"


class RecordingError(ValueError):
    """A recording that cannot be used; the message is one line and names the file."""


class NonFiniteSamplesWarning(UserWarning):
    """A recording holds NaN/Inf samples: they pass through and the receiver flags the
    CAF windows holding them; `gr-bistatic track` then exits non-zero after writing."""


def recording_paths(path):
    """(meta_path, data_path) from NAME, NAME.sigmf-meta or NAME.sigmf-data."""
    path = os.fspath(path)
    if path.endswith(".sigmf") and os.path.isfile(path):
        raise RecordingError(f"{path}: SigMF archives are not read; extract it (tar xf) and "
                             f"give the .sigmf-meta file")
    for ext in (".sigmf-meta", ".sigmf-data", ".sigmf"):
        if path.endswith(ext):
            path = path[: -len(ext)]
            break
    return path + ".sigmf-meta", path + ".sigmf-data"


def parse_datetime(text):
    """SigMF core:datetime (ISO 8601 UTC, e.g. 2026-05-01T12:00:00.123456789Z) -> (secs, frac):
    whole Unix seconds and the fraction, kept apart so that nanoseconds survive; None if it
    does not parse."""
    import calendar
    import re
    m = re.fullmatch(r"(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(\.\d+)?"
                     r"(Z|[+-]00:?00)?", str(text).strip())
    if not m:
        return None
    try:
        secs = calendar.timegm(tuple(int(g) for g in m.groups()[:6]))
    except (ValueError, OverflowError):
        return None
    return int(secs), float(m.group(7) or 0.0)


def format_datetime(secs, frac=0.0):
    """(Unix secs, frac) -> SigMF core:datetime, to the nanosecond."""
    import datetime
    whole = int(secs) + int(math.floor(frac))
    ns = int(round((frac - math.floor(frac)) * 1e9))
    if ns == 1000000000:
        whole, ns = whole + 1, 0
    t = datetime.datetime.fromtimestamp(whole, datetime.timezone.utc)
    return t.strftime("%Y-%m-%dT%H:%M:%S") + f".{ns:09d}Z"


def read_meta(meta_path):
    """The metadata dict; RecordingError when missing, unreadable or not JSON."""
    try:
        with open(meta_path, "r", encoding="utf-8") as f:
            meta = json.load(f)
    except FileNotFoundError:
        raise RecordingError(f"{meta_path}: metadata file not found") from None
    except OSError as e:
        raise RecordingError(f"{meta_path}: cannot read metadata ({e.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RecordingError(f"{meta_path}: malformed SigMF metadata (not JSON: "
                             f"{str(e).splitlines()[0]})") from None
    if not isinstance(meta, dict):
        raise RecordingError(f"{meta_path}: malformed SigMF metadata (not a JSON object)")
    return meta


class SigmfRecording:
    """A recording opened for reading (metadata checked; the samples are read only by read()).

    Attributes: meta_path, data_path, datatype, sample_rate_hz, carrier_hz,
    num_channels, num_surveillance (= num_channels - 1), num_samples (per channel),
    start_time: (Unix secs, frac) of the first sample from captures[0] core:datetime, or None.
    read(start, count) -> complex64 (num_channels, count).
    A later capture that changes core:frequency (a retune) is refused. The length is the data
    file's, or the "recording" annotation this module's writer puts from sample 0; other
    annotations (another tool's "recording" over a sub-range) describe parts and are not read.
    """

    def __init__(self, path, min_channels=1):
        self.meta_path, self.data_path = recording_paths(path)
        meta = read_meta(self.meta_path)
        mp = self.meta_path
        g = meta.get("global")
        if not isinstance(g, dict):
            raise RecordingError(f"{mp}: incomplete SigMF metadata: no 'global' object")
        dt = g.get("core:datatype")
        if dt is None:
            raise RecordingError(f"{mp}: incomplete SigMF metadata: missing global core:datatype")
        if dt not in DATATYPES:
            raise RecordingError(f"{mp}: datatype {dt!r} not supported (cf32_le or ci16_le)")
        fs = g.get("core:sample_rate")
        if fs is None:
            raise RecordingError(f"{mp}: incomplete SigMF metadata: missing global core:sample_rate")
        if not isinstance(fs, (int, float)) or isinstance(fs, bool) or not (np.isfinite(fs) and fs > 0):
            raise RecordingError(f"{mp}: malformed SigMF metadata: core:sample_rate {fs!r}")
        nch = g.get("core:num_channels", 1)
        if not isinstance(nch, int) or isinstance(nch, bool) or nch < 1:
            raise RecordingError(f"{mp}: malformed SigMF metadata: core:num_channels {nch!r}")
        if nch < min_channels:
            raise RecordingError(f"{mp}: {nch} channel(s), need at least {min_channels} "
                                 f"(reference + surveillance)")
        caps = meta.get("captures")
        if not isinstance(caps, list) or not caps or not isinstance(caps[0], dict):
            raise RecordingError(f"{mp}: incomplete SigMF metadata: no captures")
        fc = caps[0].get("core:frequency")
        if fc is None:
            raise RecordingError(f"{mp}: incomplete SigMF metadata: missing captures[0] core:frequency")
        if not isinstance(fc, (int, float)) or isinstance(fc, bool) or not (np.isfinite(fc) and fc > 0):
            raise RecordingError(f"{mp}: malformed SigMF metadata: core:frequency {fc!r}")
        for c in caps[1:]:
            f2 = c.get("core:frequency", fc) if isinstance(c, dict) else fc
            if f2 != fc:
                raise RecordingError(f"{mp}: a later capture (from sample "
                                     f"{c.get('core:sample_start')}) retunes {fc!r} Hz -> {f2!r} "
                                     f"Hz: not supported, split the recording at the retune")
        self.start_time = None
        dtime = caps[0].get("core:datetime")
        if dtime is not None:
            self.start_time = parse_datetime(dtime)
            if self.start_time is None:
                warnings.warn(f"{mp}: captures[0] core:datetime {dtime!r} is not ISO 8601 UTC: "
                              f"ignored")
        self.datatype, self.sample_rate_hz, self.carrier_hz = dt, float(fs), float(fc)
        self.num_channels = nch
        self.num_surveillance = nch - 1
        self.meta = meta
        frame = DATATYPES[dt] * nch
        try:
            size = os.path.getsize(self.data_path)
        except OSError:
            raise RecordingError(f"{self.data_path}: data file not found") from None
        if not os.access(self.data_path, os.R_OK):
            raise RecordingError(f"{self.data_path}: data file not readable")
        have = size // frame
        declared = None
        ours = g.get("core:recorder") == RECORDER
        for a in meta.get("annotations") or []:
            if ours and isinstance(a, dict) and a.get("core:label") == "recording" and \
                    a.get("core:sample_start", 0) == 0 and \
                    isinstance(a.get("core:sample_count"), int):
                declared = a["core:sample_count"]
        if declared is not None and declared > have:
            raise RecordingError(f"{self.data_path}: truncated: metadata says {declared} samples, "
                                 f"the file holds {have}")
        if declared is not None and have > declared:
            raise RecordingError(f"{self.data_path}: {size} bytes where the metadata says "
                                 f"{declared} samples of {nch} channels ({declared * frame} bytes): "
                                 f"core:num_channels or core:datatype wrong?")
        if declared is None and size % frame:
            # whole sample values that do not fill whole samples of every channel: the file was
            # written with another channel count; a part of one value: the recording was cut
            if size % DATATYPES[dt] == 0:
                raise RecordingError(
                    f"{self.data_path}: {size // DATATYPES[dt]} {dt} values do not divide into "
                    f"{nch} channels (core:num_channels wrong, or the file cut inside a sample?)")
            warnings.warn(f"{self.data_path}: partial last sample, {size % frame} trailing bytes "
                          f"ignored")
        self.num_samples = declared if declared is not None else have
        if self.num_samples == 0:
            raise RecordingError(f"{self.data_path}: no samples")
        self._nan_warned = False

    @property
    def duration_s(self):
        return self.num_samples / self.sample_rate_hz

    def read(self, start, count):
        """count samples of every channel from start: complex64 (num_channels, count)."""
        start, count = int(start), int(count)
        count = max(0, min(count, self.num_samples - start))
        frame = DATATYPES[self.datatype] * self.num_channels
        raw = np.fromfile(self.data_path, np.uint8, count * frame, offset=start * frame)
        if self.datatype == "cf32_le":
            block = raw.view(np.complex64).reshape(count, self.num_channels)
        else:
            block = raw.view(np.int16).reshape(count, self.num_channels, 2)
        if self.datatype == "cf32_le":
            out = np.ascontiguousarray(block.T)
            self._check_finite(start, block)
        else:
            out = np.empty((self.num_channels, count), np.complex64)
            v = out.view(np.float32).reshape(self.num_channels, count, 2)
            np.multiply(block.transpose(1, 0, 2), np.float32(1 / CI16_SCALE), out=v)
        return out

    def _check_finite(self, start, block):
        """One NonFiniteSamplesWarning per recording, if block (cf32 samples start.. of every
        channel) holds NaN or Inf."""
        if self._nan_warned:
            return
        finite = np.isfinite(np.asarray(block).view(np.float32)).all(axis=1)
        if not finite.all():
            self._nan_warned = True
            time_s = (start + int(np.argmin(finite))) / self.sample_rate_hz
            warnings.warn(f"{self.data_path}: NaN/Inf samples from {time_s:.3f} s (passed "
                          f"through, the receiver flags them)", NonFiniteSamplesWarning)

def aligned_start_times(recordings):
    """The receivers' start times ((Unix secs, frac) each, from core:datetime) when every
    recording has one, else None (then they are aligned by their first samples: one line says
    so when only some have it). RecordingError when the recordings do not overlap in time."""
    starts = [r.start_time for r in recordings]
    if all(s is None for s in starts):
        log.info("recordings without core:datetime: receivers aligned by their first samples")
        return None
    if any(s is None for s in starts):
        lacking = [r.meta_path for r, s in zip(recordings, starts) if s is None]
        warnings.warn(f"{lacking[0]}: no core:datetime while other recordings have one: "
                      f"receivers aligned by their first samples, not by time")
        return None
    t0 = min(s[0] for s in starts)
    spans = [(s[0] - t0 + s[1], s[0] - t0 + s[1] + r.duration_s) for r, s in zip(recordings, starts)]
    if max(a for a, _ in spans) >= min(b for _, b in spans):
        first = min(range(len(spans)), key=lambda k: spans[k][1])
        last = max(range(len(spans)), key=lambda k: spans[k][0])
        raise RecordingError(f"{recordings[last].meta_path}: starts "
                             f"{spans[last][0] - spans[first][1]:.3f} s after "
                             f"{recordings[first].data_path} ends (core:datetime): the "
                             f"recordings do not overlap")
    return starts


def make_meta(sample_rate_hz, carrier_hz, num_channels, datatype, sample_count=None,
              description=None, extra_global=None, start_time=None, hw=None, author=None):
    """A SigMF metadata dict of the contract (validated). start_time: (Unix secs, frac) of the
    first sample, written as captures[0] core:datetime; hw, author: core:hw, core:author."""
    if datatype not in DATATYPES:
        raise ValueError(f"datatype must be one of {sorted(DATATYPES)}, got {datatype!r}")
    if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
    if not (np.isfinite(carrier_hz) and carrier_hz > 0):
        raise ValueError(f"carrier_hz must be positive, got {carrier_hz}")
    if int(num_channels) < 1:
        raise ValueError(f"num_channels must be >= 1, got {num_channels}")
    g = {"core:datatype": datatype, "core:sample_rate": float(sample_rate_hz),
         "core:num_channels": int(num_channels), "core:recorder": RECORDER,
         "core:description": description or
         "gr-bistatic receiver: channel 0 reference, channels 1..M surveillance array elements"}
    try:
        import sigmf
        g["core:version"] = sigmf.__specification__
    except Exception:  # validation below is skipped too then
        g["core:version"] = "1.2.0"
    if hw:
        g["core:hw"] = str(hw)
    if author:
        g["core:author"] = str(author)
    g.update(extra_global or {})
    capture = {"core:sample_start": 0, "core:frequency": float(carrier_hz)}
    if start_time is not None:
        capture["core:datetime"] = format_datetime(*start_time)
    meta = {"global": g, "captures": [capture], "annotations": []}
    if sample_count is not None:
        meta["annotations"].append({"core:sample_start": 0, "core:sample_count": int(sample_count),
                                    "core:label": "recording"})
    try:
        from sigmf import validate
    except ImportError:
        return meta
    validate.validate(meta)
    return meta


def write_meta(meta_path, meta):
    tmp = meta_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    os.replace(tmp, meta_path)


class SigmfWriter:
    """Writes a recording: write(block) with block complex (num_channels, n); close().

    The metadata is written when the writer opens (no length yet: a reader then
    takes the data file's size) and rewritten with the length on close().
    ci16_le: value * 32768 rounded and clipped to int16 (scale the signal so its
    peaks stay below 1); cf32_le stores the values as they are.
    start_time ((Unix secs, frac) of the first sample; also set_start_time() before close()),
    hw and author go into core:datetime, core:hw and core:author.
    """

    def __init__(self, path, sample_rate_hz, carrier_hz, num_channels, datatype="ci16_le",
                 description=None, start_time=None, hw=None, author=None):
        self.meta_path, self.data_path = recording_paths(path)
        self.args = (sample_rate_hz, carrier_hz, int(num_channels), datatype, description)
        self.meta_fields = dict(start_time=start_time, hw=hw, author=author)
        self._meta()  # refuses bad parameters now
        self.num_channels = int(num_channels)
        self.datatype = datatype
        self.num_samples = 0
        self.clipped = 0
        self._f = None

    def open(self):
        if self._f is not None:
            return
        d = os.path.dirname(os.path.abspath(self.data_path))
        os.makedirs(d, exist_ok=True)
        self._f = open(self.data_path, "wb")
        self.num_samples = 0
        write_meta(self.meta_path, self._meta())

    def _meta(self, sample_count=None):
        return make_meta(*self.args[:4], sample_count=sample_count, description=self.args[4],
                         **self.meta_fields)

    def set_start_time(self, secs, frac=0.0):
        """The device time of the first sample (an rx_time tag), for core:datetime."""
        self.meta_fields["start_time"] = (int(secs), float(frac))

    def write(self, block):
        """Append samples: block is (num_channels, n) complex, or a list of channel arrays."""
        if self._f is None:
            self.open()
        chans = list(block) if not isinstance(block, np.ndarray) else block
        if len(chans) != self.num_channels:
            raise ValueError(f"block must have {self.num_channels} channels, got {len(chans)}")
        n = len(chans[0])
        if n == 0:
            return
        C = self.num_channels
        buf = np.empty((n, C), np.complex64)  # interleave: one strided copy per channel
        for c in range(C):
            buf[:, c] = chans[c][:n]
        if self.datatype == "ci16_le":
            f = buf.view(np.float32)
            f *= np.float32(CI16_SCALE)
            if f.max() > 32767 or f.min() < -32767:
                self.clipped += int(np.count_nonzero(np.abs(f) > 32767))
                np.clip(f, -32767, 32767, out=f)
            np.rint(f, out=f)
            buf = f.astype(np.int16)
        self._f.write(memoryview(buf).cast("B"))
        self.num_samples += n

    def close(self):
        if self._f is None:
            return
        self._f.close()
        self._f = None
        write_meta(self.meta_path, self._meta(self.num_samples))
        if self.clipped:
            warnings.warn(f"{self.data_path}: {self.clipped} values clipped to the int16 range")

    def truncate(self, num_samples):
        """After close(): keep the first num_samples samples (per channel) and say so in the
        metadata (an interrupted simulation cuts every receiver to the shortest)."""
        if self._f is not None:
            raise RuntimeError(f"{self.data_path}: truncate() before close()")
        n = min(int(num_samples), self.num_samples)
        os.truncate(self.data_path, n * DATATYPES[self.datatype] * self.num_channels)
        self.num_samples = n
        write_meta(self.meta_path, self._meta(n))


# --------------------------------------------------------------------------
# GNU Radio blocks
# --------------------------------------------------------------------------
try:
    from gnuradio import gr
    import pmt
except ImportError:  # the plain classes above work without GNU Radio
    gr = None

if gr is not None:
    class sigmf_source(gr.hier_block2):
        """SigMF recording -> 1 + M complex streams (out0 reference, out1..M surveillance).

        Adds the stream tag "eos" (PMT_T) on the last item of every output, then
        ends the flowgraph. repeat=True loops forever (no "eos").
        length_multiple: play only a whole number of these items (the CAF detector's hop),
        so that the "eos" tag falls on an item the detector consumes.
        output_type: "fc32" (complex float) or, for a ci16_le recording, "sc16" (the complex
        int16 samples as they are: half the bytes, for the multi-CIT canceller's sc16 input);
        "native" picks sc16 for ci16_le and fc32 for cf32_le (self.output_type says which).
        rx_time: tag the first item of every output with rx_time = the recording's
        captures[0] core:datetime (Unix time), when it has one, so that the CAF detector
        timestamps it as it would a device's stream and receivers are aligned by time;
        False: no tag (time counts from the first sample).
        The metadata is checked here; the samples stream from the C++ recording_source
        (no Python, and no GIL, in the sample path), which counts NaN/Inf samples as they
        pass: nonfinite_samples() after the run, and warn_nonfinite() turns them into a
        NonFiniteSamplesWarning.
        """

        def __init__(self, meta_path, repeat=False, min_channels=2, expected_channels=None,
                     length_multiple=1, output_type="fc32", rx_time=True):
            from .bistatic_python import recording_source
            self.recording = rec = SigmfRecording(meta_path, min_channels=min_channels)
            if output_type not in ("fc32", "sc16", "native"):
                raise ValueError(f"output_type must be 'fc32', 'sc16' or 'native', got "
                                 f"{output_type!r}")
            if output_type == "native":
                output_type = "sc16" if rec.datatype == "ci16_le" else "fc32"
            if output_type == "sc16" and rec.datatype != "ci16_le":
                raise RecordingError(f"{rec.meta_path}: {rec.datatype} samples, output type "
                                     f"sc16 needs ci16_le")
            self.output_type = output_type
            if expected_channels is not None and int(expected_channels) != rec.num_channels:
                raise RecordingError(f"{rec.meta_path}: {rec.num_channels} channels, the block "
                                     f"is set for {int(expected_channels)}")
            if int(length_multiple) < 1:
                raise ValueError(f"length_multiple must be >= 1, got {length_multiple}")
            self.num_samples = rec.num_samples // int(length_multiple) * int(length_multiple)
            if self.num_samples == 0:
                raise RecordingError(f"{rec.data_path}: {rec.num_samples} samples, shorter than "
                                     f"one hop of {int(length_multiple)}")
            nch = rec.num_channels
            itemsize = 2 * gr.sizeof_short if output_type == "sc16" else gr.sizeof_gr_complex
            gr.hier_block2.__init__(self, "bistatic_sigmf_source", gr.io_signature(0, 0, 0),
                                    gr.io_signature(nch, nch, itemsize))
            self.repeat = bool(repeat)
            self.source = recording_source(rec.data_path, nch, rec.datatype == "ci16_le",
                                           self.num_samples, self.repeat, output_type,
                                           rec.sample_rate_hz)
            self.start_time = rec.start_time if rx_time else None
            if self.start_time is not None:
                self.source.set_start_time(*self.start_time)
            for c in range(nch):
                self.connect((self.source, c), (self, c))

        def nonfinite_samples(self):
            """Samples (of all channels) read so far that held NaN or Inf."""
            return self.source.nonfinite_samples()

        def warn_nonfinite(self):
            """One NonFiniteSamplesWarning if the samples read so far held NaN/Inf."""
            first = self.source.first_nonfinite_sample()
            if first >= 0:
                rec = self.recording
                warnings.warn(f"{rec.data_path}: NaN/Inf samples from "
                              f"{first / rec.sample_rate_hz:.3f} s ({self.nonfinite_samples()} "
                              f"samples; passed through, the receiver flags them)",
                              NonFiniteSamplesWarning)

        @property
        def sample_rate_hz(self):
            return self.recording.sample_rate_hz

    class sigmf_sink(gr.sync_block):
        """num_channels complex streams -> one SigMF recording (interleaved channels).

        path: NAME, NAME.sigmf-meta or NAME.sigmf-data. datatype: ci16_le
        (round(value * 32768), clipped, counted in a warning) or cf32_le. The
        metadata is written at construction without a length (readers then use
        the data size) and completed with the length when the "eos" tag arrives,
        or by close(). (No Python start()/stop() overrides: not needed, and the
        data is written in work().) The first rx_time tag of input 0 (a device's time) gives
        core:datetime of the first sample; hw and author: core:hw and core:author.
        """

        def __init__(self, path, sample_rate_hz, carrier_hz, num_channels=2, datatype="ci16_le",
                     hw="", author=""):
            self.writer = SigmfWriter(path, sample_rate_hz, carrier_hz, num_channels, datatype,
                                      hw=hw or None, author=author or None)
            self.sample_rate_hz = float(sample_rate_hz)
            self._have_time = False
            self.meta_path, self.data_path = self.writer.meta_path, self.writer.data_path
            gr.sync_block.__init__(self, name="bistatic_sigmf_sink",
                                   in_sig=[np.complex64] * int(num_channels), out_sig=None)
            self.writer.open()
            self._closed = False
            self._written = 0
            self.error = None      # why writing stopped (a full disk), for the job to report
            self._eos = False

        @property
        def samples_written(self):
            """Samples per channel written so far."""
            return self._written

        @property
        def finished(self):
            """True once the "eos" tag arrived (the recording is complete)."""
            return self._eos

        def _take_rx_time(self, tag):
            v = tag.value
            if not (pmt.is_tuple(v) and pmt.length(v) >= 2):
                return
            secs, frac = pmt.tuple_ref(v, 0), pmt.tuple_ref(v, 1)
            if not (pmt.is_integer(secs) or pmt.is_uint64(secs)) or not pmt.is_number(frac):
                return
            secs = pmt.to_uint64(secs) if pmt.is_uint64(secs) else pmt.to_long(secs)
            # the time of sample 0 from the tag's sample
            frac = pmt.to_double(frac) - tag.offset / self.sample_rate_hz
            whole = math.floor(frac)
            self.writer.set_start_time(int(secs) + whole, frac - whole)
            self._have_time = True

        def close(self):
            """Close the data file and complete the metadata (idempotent)."""
            if not self._closed:
                self._closed = True
                self.writer.close()

        def work(self, input_items, output_items):
            n = len(input_items[0])
            if self._closed:
                return n
            if not self._have_time:
                for t in self.get_tags_in_window(0, 0, n, pmt.intern("rx_time")):
                    self._take_rx_time(t)
                    break
            tags = self.get_tags_in_window(0, 0, n, pmt.intern("eos"))
            end = n if not tags else int(min(t.offset for t in tags) - self.nitems_read(0)) + 1
            try:
                self.writer.write([x[:end] for x in input_items])
            except OSError as e:  # a full disk: kept for the job to report, the block ends
                self.error = f"{self.writer.data_path}: cannot write ({e.strerror})"
                self._closed = True
                return -1
            self._written += end
            if tags:
                self._eos = True
                self.close()
            return n
