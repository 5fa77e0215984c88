# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Straightforward numpy versions of the canceller and the CAF detector.

They are the yardstick of the benchmark (tests/bench/bench.py): the same work as
the C++ blocks with the same parameters, written the obvious vectorised way and
without the C++ blocks' tricks (no sliding estimation windows, no reuse of the
overlapping CAF windows: every window is computed from scratch).

Also usable on their own, e.g. to cross-check a CAF by eye::

    cleaned = eca_b(ref, surv, fs, taps=16, sub_cit_s=0.1)
    caf = caf_windows(ref, cleaned, fs, window_s=0.5, hop_s=0.05,
                      max_doppler_hz=200, delay_bins=16, decimation=3125)
"""

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def eca_b(ref, surv, sample_rate_hz, taps, sub_cit_s, doppler_taps=0,
          regularization=1e-6, estimation_decimation=1):
    """ECA-B: batch least squares per sub-CIT, projection subtracted.

    Per sub-CIT of ``sub_cit_s`` seconds, ``surv`` is projected on ``taps`` delayed
    copies of ``ref`` (delays 0..taps-1 samples; history across the sub-CIT
    boundary is taken from the previous samples), plus copies shifted by +-p/T_c
    Hz for p = 1..doppler_taps. Normal equations with diagonal loading
    ``regularization`` * trace/dim. With ``estimation_decimation`` = D > 1 the
    weights are estimated on every D-th sample only (the subtraction uses all).
    Returns the cleaned surveillance channel (same length and dtype).
    """
    ref = np.asarray(ref)
    surv = np.asarray(surv)
    n_seg = int(round(sub_cit_s * sample_rate_hz))
    if taps < 1 or n_seg < taps:
        raise ValueError("taps must be >= 1 and the sub-CIT longer than taps")
    ref_pad = np.concatenate([np.zeros(taps - 1, ref.dtype), ref])
    out = np.empty_like(surv)
    n_total = len(surv)
    for start in range(0, n_total, n_seg):
        n = min(n_seg, n_total - start)
        if n < taps:
            out[start:start + n] = surv[start:start + n]
            continue
        seg = ref_pad[start:start + n + taps - 1]
        # row k = ref delayed by k samples over this sub-CIT
        basis = np.ascontiguousarray(sliding_window_view(seg, n)[::-1])
        if doppler_taps:
            t_s = np.arange(n, dtype=np.float64) / sample_rate_hz
            rows = [basis]
            for p in range(1, doppler_taps + 1):
                for sign in (1.0, -1.0):
                    rot = np.exp(2j * np.pi * sign * p / sub_cit_s * t_s).astype(ref.dtype)
                    rows.append(basis * rot)
            basis = np.concatenate(rows, axis=0)
        s = surv[start:start + n]
        est = basis[:, ::estimation_decimation] if estimation_decimation > 1 else basis
        s_est = s[::estimation_decimation] if estimation_decimation > 1 else s
        est_c = est.conj()
        gram = est_c @ est.T
        rhs = est_c @ s_est
        load = regularization * np.real(np.trace(gram)) / gram.shape[0]
        gram[np.diag_indices_from(gram)] += load
        w = np.linalg.solve(gram, rhs)
        out[start:start + n] = s - w.astype(surv.dtype) @ basis
    return out


def doppler_axis(sample_rate_hz, window_s, max_doppler_hz):
    """Doppler bins (Hz) of caf_windows: bin spacing 1/window_s, |f| <= max."""
    df = 1.0 / window_s
    kmax = int(np.floor(max_doppler_hz / df + 1e-9))
    return np.arange(-kmax, kmax + 1) * df


def caf_windows(ref, surv, sample_rate_hz, window_s, hop_s, max_doppler_hz,
                delay_bins, decimation, taper=True):
    """|R(f)| (max over delay bins 0..delay_bins-1) per hop, each window from scratch.

    Window ending at sample e = window + h*hop (h = 0, 1, ...): per delay d the
    product surv[n] conj(ref[n-d]) is decimated by summing blocks of
    ``decimation`` samples, Hann tapered (``taper``), then FFT'd (bin spacing
    1/window_s); the bins with
    |f| <= max_doppler_hz are kept. Returns (doppler_hz, caf) with caf of shape
    (hops, bins), linear magnitude.
    """
    n_win = int(round(window_s * sample_rate_hz))
    n_hop = int(round(hop_s * sample_rate_hz))
    if n_win % decimation:
        raise ValueError("decimation must divide the window length")
    n_dec = n_win // decimation
    doppler_hz = doppler_axis(sample_rate_hz, window_s, max_doppler_hz)
    bins = np.round(doppler_hz * window_s).astype(int) % n_dec
    ref_pad = np.concatenate([np.zeros(delay_bins - 1, ref.dtype), ref])
    window = np.hanning(n_dec).astype(np.float32) if taper else np.ones(n_dec, np.float32)
    ends = range(n_win, len(surv) + 1, n_hop)
    caf = np.empty((len(ends), len(doppler_hz)))
    for h, end in enumerate(ends):
        start = end - n_win
        s = surv[start:end]
        best = np.zeros(len(doppler_hz))
        for d in range(delay_bins):
            r = ref_pad[start + delay_bins - 1 - d:end + delay_bins - 1 - d]
            dec = (s * r.conj()).reshape(n_dec, decimation).sum(axis=1)
            np.maximum(best, np.abs(np.fft.fft(dec * window)[bins]), out=best)
        caf[h] = best
    return doppler_hz, caf


def adaptive_threshold(caf, gamma, cells, guard=0):
    """The paper's detector on each row of ``caf`` (linear |R|).

    beta(f) = gamma/(2P+1) * sum_{p=-P..P} |R(f + p df)| (guard cells around f
    excluded from the sum, edges padded by reflection); detected where
    |R| >= beta and |R| is a local maximum. Returns a boolean mask like caf.
    """
    kernel = np.ones(2 * cells + 1)
    if guard:
        kernel[cells - guard:cells + guard + 1] = 0.0
    kernel *= gamma / kernel.sum()
    padded = np.pad(caf, ((0, 0), (cells, cells)), mode="reflect")
    beta = np.stack([np.convolve(row, kernel, mode="valid") for row in padded])
    local_max = np.zeros_like(caf, dtype=bool)
    local_max[:, 1:-1] = (caf[:, 1:-1] >= caf[:, :-2]) & (caf[:, 1:-1] >= caf[:, 2:])
    return (caf >= beta) & local_max
