# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""LTE-like downlink illuminator, generated in a stream.

The waveform follows the LTE FDD downlink timing: 15 kHz subcarriers, normal
cyclic prefix (14 symbols per 1 ms subframe, the first CP of each 0.5 ms slot
longer), cell-specific reference signals (port 0) on symbols 0 and 4 of every
slot, PSS and SSS in the central 62 subcarriers of subframes 0 and 5 (every
5 ms), PBCH in subframe 0, a control region of 1-3 symbols, and data PRBs whose
fraction (the traffic load) changes every subframe. SSS and the reference
signal values are pseudo-random QPSK (LTE-like, not bit-exact LTE).

It is synthesised with an FFT at an LTE rate (N * 15 kHz, N a multiple of 128)
and brought to the requested sample rate by a rational polyphase resampler
that carries its state across calls, so any number of calls of any sizes gives
the same samples as one call (`LteDownlink.generate`). Average power is 1.
"""

from fractions import Fraction
import math

import numpy as np
from scipy import fft as sfft

SUBCARRIER_SPACING_HZ = 15e3
RB_SUBCARRIERS = 12
SYMBOLS_PER_SUBFRAME = 14
PSS_ROOTS = (25, 29, 34)  # Zadoff-Chu roots for N_ID2 = 0, 1, 2


def pss_sequence(n_id2):
    """The 62 PSS values (Zadoff-Chu, length 63 without its centre)."""
    u = PSS_ROOTS[n_id2]
    n = np.arange(62)
    m = np.where(n < 31, n * (n + 1), (n + 1) * (n + 2))
    return np.exp(-1j * np.pi * u * m / 63)


def pss_waveform(n_id2, fft_size):
    """Time-domain PSS symbol (no CP) at fft_size * 15 kHz, unit RE power."""
    grid = np.zeros(fft_size, complex)
    k = np.r_[np.arange(-31, 0), np.arange(1, 32)]
    grid[k % fft_size] = pss_sequence(n_id2)
    return np.fft.ifft(grid) * fft_size / np.sqrt(62)


class FftResampler:
    """Streaming rational resampler by overlap-save in the frequency domain.

    Blocks of the input are transformed, the bins inside |f| < min(rates)/2 are
    kept under a real, even taper (flat to passband_hz / 2, raised cosine to
    the edge) and transformed back at the output rate. The taper is zero-phase,
    so output sample n is the input at time n / rate_out (no delay); blocks sit
    at fixed places in the stream, so chunking never changes a sample.
    """

    def __init__(self, rate_in_hz, rate_out_hz, passband_hz, block_in=40000):
        ratio = Fraction(rate_out_hz / rate_in_hz).limit_denominator(100000)
        if abs(float(ratio) * rate_in_hz - rate_out_hz) > 1e-9 * rate_out_hz:
            raise ValueError(f"sample rate {rate_out_hz} is not a rational multiple of {rate_in_hz}")
        self.up, self.down = ratio.numerator, ratio.denominator
        U, D = self.up, self.down
        # transform length (b + 2c) units of D inputs / U outputs: a power of two
        total = 1 << max(3, int(math.ceil(math.log2(max(block_in / D, 1)))))
        # margin: the taper's impulse response has decayed far below 1e-5 there
        self._c = max(1, int(math.ceil(0.05 * total)), int(math.ceil(200 / D)))
        while total - 2 * self._c < self._c:
            total *= 2
        self._b = total - 2 * self._c
        self._nin, self._nout = D * (self._b + 2 * self._c), U * (self._b + 2 * self._c)
        edge = min(rate_in_hz, rate_out_hz) / 2
        f_pass = min(passband_hz / 2, 0.95 * edge)
        n_keep = min(self._nin, self._nout)
        f = np.fft.fftfreq(n_keep, 1.0 / (n_keep * rate_in_hz / self._nin))
        taper = np.clip((edge - np.abs(f)) / (edge - f_pass), 0, 1)
        self._taper = (np.sin(np.pi / 2 * taper) ** 2 * self._nout / self._nin).astype(np.float32)
        self._n_keep = n_keep
        self._buf = np.zeros(D * self._c, np.complex64)

    def process(self, x):
        """Resample the next input samples; returns whatever output is complete."""
        from numpy.lib.stride_tricks import as_strided
        U, D, b, c = self.up, self.down, self._b, self._c
        buf = np.concatenate([self._buf, np.asarray(x, np.complex64)])
        nblk = (len(buf) - 2 * D * c) // (D * b)
        if nblk <= 0:
            self._buf = buf
            return np.zeros(0, np.complex64)
        segs = as_strided(buf, (nblk, self._nin), (D * b * buf.itemsize, buf.itemsize),
                          writeable=False)
        spec = sfft.fft(segs, axis=1)
        h = self._n_keep // 2
        out = np.zeros((nblk, self._nout), np.complex64)
        out[:, :h] = spec[:, :h] * self._taper[:h]
        out[:, -h:] = spec[:, -h:] * self._taper[-h:]
        y = sfft.ifft(out, axis=1, overwrite_x=True)
        self._buf = buf[nblk * D * b:].copy()
        return y[:, U * c:U * (c + b)].ravel()

    def latency_in(self):
        """Input samples held back before output is complete."""
        return 2 * self.down * self._c + self.down * self._b


class LteDownlink:
    """Stream of an LTE-like downlink at sample_rate_hz, unit average power.

    bandwidth_hz: the slice the occupied subcarriers must stay in (default the
    2.5 MHz slice); 90 % of min(bandwidth, sample rate) is filled with whole
    resource blocks (12 RB = 2.16 MHz at 2.5 MS/s). load_range: the fraction
    of data PRBs occupied, drawn uniformly per subframe. Frames (10 subframes)
    are drawn whole, so the stream does not depend on how it is requested.
    """

    FRAMES_PER_BATCH = 5

    def __init__(self, sample_rate_hz=2.5e6, cell_id=142, seed=0, bandwidth_hz=2.5e6,
                 load_range=(0.2, 1.0)):
        if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
        if not (0 <= cell_id < 504):
            raise ValueError(f"cell_id must be 0..503, got {cell_id}")
        lo, hi = load_range
        if not (0 <= lo <= hi <= 1):
            raise ValueError(f"load_range must satisfy 0 <= low <= high <= 1, got {load_range}")
        self.sample_rate_hz = float(sample_rate_hz)
        self.cell_id = int(cell_id)
        self.load_range = (float(lo), float(hi))
        usable = 0.9 * min(bandwidth_hz, sample_rate_hz)
        self.num_rb = int(usable // (RB_SUBCARRIERS * SUBCARRIER_SPACING_HZ))
        if self.num_rb < 6:
            raise ValueError(f"sample_rate_hz/bandwidth_hz too small for 6 resource blocks "
                             f"({usable / 1e6:.3f} MHz usable)")
        self.num_subcarriers = nsc = self.num_rb * RB_SUBCARRIERS
        self.occupied_hz = (nsc + 1) * SUBCARRIER_SPACING_HZ
        N = 128
        while N * SUBCARRIER_SPACING_HZ < sample_rate_hz or N < nsc + 8:
            N *= 2
        self.fft_size = N
        self.lte_rate_hz = N * SUBCARRIER_SPACING_HZ
        self.cp_long, self.cp_short = 160 * N // 2048, 144 * N // 2048
        half = nsc // 2
        k = np.r_[np.arange(-half, 0), np.arange(1, half + 1)]  # ascending, DC unused
        self._bins = k % N
        idx = []  # subframe waveform = ifft symbols (14, N) flattened, read at idx
        for l in range(SYMBOLS_PER_SUBFRAME):
            cp = self.cp_long if l % 7 == 0 else self.cp_short
            idx.append(l * N + np.r_[np.arange(N - cp, N), np.arange(N)])
        self._idx = np.concatenate(idx)
        sync = np.r_[np.arange(-31, 0), np.arange(1, 32)]
        self._sync_cols = np.searchsorted(k, sync)
        self._guard_cols = np.searchsorted(k, np.r_[np.arange(-36, -31), np.arange(32, 37)])
        pbch = np.searchsorted(k, np.r_[np.arange(-36, 0), np.arange(1, 37)])
        vshift = self.cell_id % 6
        # which REs always carry power: control region is per subframe, these are fixed
        fixed = np.zeros((10, 14, nsc), bool)
        for l in (0, 4, 7, 11):  # CRS port 0: symbols 0 and 4 of each slot
            fixed[:, l, np.arange((vshift + (3 if l % 7 else 0)) % 6, nsc, 6)] = True
        fixed[0, 7:11, pbch] = True
        self._fixed = fixed
        self._pss = pss_sequence(self.cell_id % 3)
        srng = np.random.default_rng([self.cell_id, 0x555])
        self._sss = np.exp(0.5j * np.pi * srng.integers(0, 4, (2, 62)))
        self._qpsk = np.exp(0.25j * np.pi * np.array([1, 3, 5, 7])).astype(np.complex64)
        self._resampler = None
        if self.lte_rate_hz != self.sample_rate_hz:
            self._resampler = FftResampler(self.lte_rate_hz, self.sample_rate_hz, self.occupied_hz)
        self._scale = 1.0
        self._rng = np.random.default_rng([seed, 0x17E])
        # unit average power: calibrate the mean RE power once on independent frames
        cal = self._grid(np.random.default_rng([seed, 0xCA1]), 40)
        self._scale = N / np.sqrt(np.mean(np.abs(cal) ** 2) * nsc)
        self._out = np.zeros(0, np.complex64)
        if self._resampler:  # drop the resampler's zero start-up: the stream starts in a frame
            self._skip = 0

    def _grid(self, rng, frames):
        """Resource grid of whole frames: (10 * frames, 14, num_subcarriers)."""
        nsc, nrb, nsf = self.num_subcarriers, self.num_rb, 10 * frames
        sym = self._qpsk[rng.integers(0, 4, (nsf, 14, nsc), dtype=np.uint8)]
        loads = rng.uniform(*self.load_range, nsf)
        prb_on = rng.random((nsf, nrb)) < loads[:, None]
        cfi = rng.integers(1, 4, nsf)
        active = np.repeat(prb_on, RB_SUBCARRIERS, axis=1)[:, None, :] | \
            (np.arange(14)[None, :] < cfi[:, None])[:, :, None]
        active = (active.reshape(frames, 10, 14, nsc) | self._fixed).reshape(nsf, 14, nsc)
        sym *= active
        for i in range(0, nsf, 5):  # subframes 0 and 5: SSS in symbol 5, PSS in symbol 6
            sym[i, 5:7, self._guard_cols] = 0
            sym[i, 6, self._sync_cols] = self._pss
            sym[i, 5, self._sync_cols] = self._sss[(i // 5) % 2]
        return sym

    def _frames(self, frames):
        """Waveform of whole frames at the LTE rate."""
        N, nsf = self.fft_size, 10 * frames
        freq = np.zeros((nsf * 14, N), np.complex64)
        freq[:, self._bins] = self._grid(self._rng, frames).reshape(nsf * 14, -1)
        td = sfft.ifft(freq, axis=1, overwrite_x=True)
        td *= np.float32(self._scale)
        return td.reshape(nsf, 14 * N)[:, self._idx].ravel()

    def generate(self, n):
        """The next n samples (complex64) at sample_rate_hz."""
        n = int(n)
        parts, have = [self._out], len(self._out)
        while have < n:
            y = self._frames(self.FRAMES_PER_BATCH)
            if self._resampler:
                y = self._resampler.process(y)
            parts.append(y)
            have += len(y)
        buf = np.concatenate(parts)
        self._out = buf[n:]
        return buf[:n]
