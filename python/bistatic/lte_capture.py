# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Real LTE downlink captures as an illuminator (/work/shared/data/*.bin).

File format: a 128-byte header of eight (float64 magic, uint64 value) pairs
(requested and programmed centre frequency, requested and programmed sample
rate, then unused), then interleaved uint8 I/Q, value = (x - 127.5) / 128.

The capture's residual carrier offset is estimated from the PSS and removed; the DC of the dongle is removed; the waveform is
resampled to the simulator's rate, normalised to unit power, and looped with
a crossfade for scenarios longer than the capture.
"""

import math
import os

import numpy as np

from .lte import FftResampler, SUBCARRIER_SPACING_HZ, pss_waveform

HEADER_BYTES = 128


class CaptureError(ValueError):
    """A capture file that cannot be used (one line, names the file)."""


def read_header(path):
    """Header fields of a capture: dict of centre/rate, requested and programmed."""
    try:
        with open(path, "rb") as f:
            raw = f.read(HEADER_BYTES)
    except OSError as e:
        raise CaptureError(f"{path}: cannot read capture ({e.strerror})") from None
    if len(raw) < HEADER_BYTES:
        raise CaptureError(f"{path}: shorter than the {HEADER_BYTES}-byte capture header")
    values = np.frombuffer(raw, np.uint64)[1::2]
    hdr = {"requested_center_hz": float(values[0]), "center_hz": float(values[1]),
           "requested_rate_hz": float(values[2]), "sample_rate_hz": float(values[3])}
    if not (1e5 <= hdr["sample_rate_hz"] <= 1e8 and 1e6 <= hdr["center_hz"] <= 1e11):
        raise CaptureError(f"{path}: header does not look like a capture header "
                           f"(rate {hdr['sample_rate_hz']}, centre {hdr['center_hz']})")
    return hdr


def read_capture(path):
    """(header dict, complex64 samples) of a capture file."""
    hdr = read_header(path)
    raw = np.fromfile(path, np.uint8, offset=HEADER_BYTES)
    if len(raw) < 2 * 4096:
        raise CaptureError(f"{path}: only {len(raw) // 2} samples after the header")
    raw = raw[: len(raw) // 2 * 2].astype(np.float32)
    iq = ((raw[0::2] - 127.5) + 1j * (raw[1::2] - 127.5)) / 128.0
    return hdr, iq.astype(np.complex64)


def _pss_correlation(r, fs, f, template):
    """|matched filter| of r derotated by f against one PSS template."""
    nfft = 1 << int(math.ceil(math.log2(len(r) + len(template))))
    t = np.arange(len(r)) / fs
    spec = np.fft.fft(r * np.exp(-2j * math.pi * f * t), nfft)
    return np.abs(np.fft.ifft(spec * np.conj(np.fft.fft(template, nfft)))[: len(r) - len(template)])


def estimate_cfo_hz(iq, sample_rate_hz, max_offset_hz=100e3):
    """Carrier offset of an LTE downlink in iq (Hz), from its PSS.

    Coarse: the offset (5 kHz grid) and PSS root that correlate best over
    the first 30 ms. Then the PSS is found in every 5 ms window; its positions
    are fitted by a line (the dongle's sampling offset makes them drift) and
    outliers dropped. Fine: the phase advance between the two halves of every
    PSS symbol, summed: 2 pi f (N / 2) / fs, unambiguous within +-15 kHz.
    """
    fs = float(sample_rate_hz)
    N = int(round(fs / SUBCARRIER_SPACING_HZ))
    if abs(N * SUBCARRIER_SPACING_HZ - fs) > 1e-6 * fs or N % 2:
        raise ValueError(f"estimate_cfo_hz needs a sample rate that is an even multiple "
                         f"of 15 kHz, got {fs}")
    period = int(round(0.005 * fs))
    r = np.asarray(iq, np.complex64)
    r = r - r.mean()  # the dongle's DC
    if len(r) < 4 * period:
        raise ValueError("estimate_cfo_hz needs at least 20 ms of samples")
    templates = [pss_waveform(i, N).astype(np.complex64) for i in range(3)]
    seg = r[: min(len(r), 6 * period)]
    best = (-1.0, 0.0, 0)
    for f in np.arange(-max_offset_hz, max_offset_hz + 1, 5000.0):
        for i, p in enumerate(templates):
            c = _pss_correlation(seg, fs, f, p)
            nw = len(c) // period
            score = c[: nw * period].reshape(nw, period).max(axis=1).sum()
            if score > best[0]:
                best = (score, f, i)
    _, f0, n_id2 = best
    p = templates[n_id2]
    c = _pss_correlation(r, fs, f0, p)
    nw = len(c) // period
    win = c[: nw * period].reshape(nw, period)
    idx = np.arange(nw)
    pos = idx * period + win.argmax(axis=1)
    keep = np.abs(pos - idx * period - np.median(pos - idx * period)) < 0.02 * period
    for gate in (8.0, 2.0):
        if keep.sum() < 3:
            break
        fit = np.polyfit(idx[keep], pos[keep], 1)
        keep = np.abs(pos - np.polyval(fit, idx)) <= gate
    tt = np.arange(N) / fs
    acc = 0j
    for st in pos[keep]:
        x = r[st:st + N] * np.exp(-2j * math.pi * f0 * (tt + st / fs)) * np.conj(p)
        acc += np.sum(x[N // 2:]) * np.conj(np.sum(x[: N // 2]))
    return float(f0 + np.angle(acc) * fs / (2 * math.pi * (N // 2)))


class CaptureIlluminator:
    """A capture as an endless illuminator stream at sample_rate_hz, unit power.

    generate(n) -> complex64, the same interface as lte.LteDownlink. start_s
    offsets the stream (different receivers can start at different places).
    """

    def __init__(self, path, sample_rate_hz=2.5e6, start_s=0.0, crossfade_s=0.01,
                 cfo_hz=None):
        path = os.fspath(path)
        hdr, iq = read_capture(path)
        fs_in = hdr["sample_rate_hz"]
        self.header = hdr
        self.path = path
        self.cfo_hz = estimate_cfo_hz(iq, fs_in) if cfo_hz is None else float(cfo_hz)
        iq = iq - iq.mean()
        iq = iq * np.exp(-2j * math.pi * self.cfo_hz * np.arange(len(iq)) / fs_in).astype(np.complex64)
        self.sample_rate_hz = float(sample_rate_hz)
        if self.sample_rate_hz != fs_in:
            rs = FftResampler(fs_in, self.sample_rate_hz, 0.9 * min(fs_in, self.sample_rate_hz))
            n_out = int(len(iq) * self.sample_rate_hz / fs_in)
            y = rs.process(np.concatenate([iq, np.zeros(rs.latency_in() + rs.down, np.complex64)]))
            y = y[:n_out]
        else:
            y = iq
        y = y / np.sqrt(np.mean(np.abs(y) ** 2))
        F = int(round(crossfade_s * self.sample_rate_hz))
        if not 0 < F < len(y) // 4:
            raise ValueError(f"crossfade_s {crossfade_s} does not fit the capture")
        # equal-power crossfade of the end into the start (the two are uncorrelated)
        a = np.sin(0.5 * math.pi * (np.arange(F) + 0.5) / F).astype(np.float32)
        loop = y[: len(y) - F].copy()
        loop[:F] = y[:F] * a + y[len(y) - F:] * np.sqrt(1 - a * a)
        self._loop = loop.astype(np.complex64)
        self._pos = int(round(start_s * self.sample_rate_hz)) % len(self._loop)

    @property
    def loop_samples(self):
        return len(self._loop)

    def generate(self, n):
        n = int(n)
        out = np.empty(n, np.complex64)
        done = 0
        while done < n:
            k = min(n - done, len(self._loop) - self._pos)
            out[done:done + k] = self._loop[self._pos:self._pos + k]
            done += k
            self._pos = (self._pos + k) % len(self._loop)
        return out
