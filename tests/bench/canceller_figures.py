#!/usr/bin/python3
# -*- coding: utf-8 -*-
#
# Copyright 2026 gr-bistatic authors.
#
# SPDX-License-Identifier: GPL-3.0-or-later
#
"""Measured figures of the Multi-CIT canceller (docs/canceller.md).

Runs the GNU Radio block (vector sources -> bistatic.multicit_canceller -> vector sinks) on
synthetic LTE-like OFDM (random QPSK on 150 subcarriers of 14.9 kHz, normal CP, 2.5 MS/s) and
on the real capture /work/shared/data/f1860_s1.92_g0_1s_strong.bin, and prints:
  1. cancellation depth vs taps K and sub-CIT T_c (direct path at 55 dB above the noise plus
     four static echoes at delays up to K-1 samples),
  2. the Doppler notch: loss of a target echo (delay inside the taps) at its CAF cell, and
     the |f_D| below which it loses more than 3 dB, vs T_c,
  3. throughput in MS/s of the block's work() (thread CPU time, VOLK as configured).
Usage: PYTHONPATH=<build>/test_modules /usr/bin/python3 tests/bench/canceller_figures.py [--quick]
"""

import os
import sys
import time

os.environ.setdefault("GR_CONF_PERFCOUNTERS_ON", "True")  # per-block work time (thread clock)
import numpy as np
from gnuradio import gr, blocks
from gnuradio import bistatic

FS = 2.5e6
DNR_DB = 55.0
CAPTURE = "/work/shared/data/f1860_s1.92_g0_1s_strong.bin"


def ofdm(n, rng, nfft=168, used=150, ncp=12):
    nsym = n // (nfft + ncp) + 1
    k = np.arange(-used // 2, used // 2 + 1)
    k = k[k != 0][:used]
    X = np.zeros((nsym, nfft), complex)
    X[:, k % nfft] = (rng.choice([-1, 1], (nsym, used)) + 1j * rng.choice([-1, 1], (nsym, used))) / np.sqrt(2 * used)
    t = np.fft.ifft(X, axis=1) * nfft
    return np.concatenate([t[:, -ncp:], t], axis=1).ravel()[:n]


def load_capture():
    raw = np.fromfile(CAPTURE, dtype=np.uint8, offset=128).astype(np.float32)
    x = ((raw[0::2] - 127.5) + 1j * (raw[1::2] - 127.5)) / 128.0
    return (x / np.sqrt(np.mean(np.abs(x) ** 2))).astype(np.complex64)


def delayed(x, d):
    return np.concatenate([np.zeros(d, x.dtype), x[:len(x) - d]])


def clutter(ref, taps, rng):
    """direct path + four static echoes at delays up to taps-1 (-10..-25 dB)"""
    out = ref.astype(complex).copy()
    delays = sorted(set([1, max(1, taps // 4), max(1, taps // 2), taps - 1]))
    for d, g_db in zip(delays, [-10, -15, -20, -25]):
        if d < 1:
            continue
        out += 10 ** (g_db / 20) * np.exp(2j * np.pi * rng.random()) * delayed(ref, d)
    return out


def noise_like(x, dnr_db, rng):
    p = np.mean(np.abs(x) ** 2) * 10 ** (-dnr_db / 10)
    return np.sqrt(p / 2) * (rng.standard_normal(len(x)) + 1j * rng.standard_normal(len(x)))


def run_block(ref, survs, fs, **kw):
    canc = bistatic.multicit_canceller(fs, len(survs), **kw)
    tb = gr.top_block()
    srcs = [blocks.vector_source_c(np.asarray(v, np.complex64).tolist()) for v in [ref] + list(survs)]
    sinks = [blocks.vector_sink_c() for _ in srcs]
    for i, (s, k) in enumerate(zip(srcs, sinks)):
        tb.connect(s, (canc, i))
        tb.connect((canc, i), k)
    tb.run()
    return [np.array(k.data(), np.complex64) for k in sinks[1:]]


def depth_db(interf, noise, out):
    return 10 * np.log10(np.mean(np.abs(interf) ** 2) / np.mean(np.abs(out - noise) ** 2))


def caf_cell(s, x, tau, f, fs, a, b):
    n = np.arange(a, b)
    return np.sum(s[a:b] * np.conj(x[a - tau:b - tau]) * np.exp(-2j * np.pi * f * n / fs))


def table_depth(ref, fs, taps_list, cit_list, label, rng, **kw):
    print("\n## Cancellation depth, %s (dB of direct+clutter removed; DNR %g dB)" % (label, DNR_DB))
    print("| K \\ T_c (s) | " + " | ".join("%g" % c for c in cit_list) + " |")
    print("|---" * (len(cit_list) + 1) + "|")
    for K in taps_list:
        interf = clutter(ref, K, rng)
        noise = noise_like(interf, DNR_DB, rng)
        surv = interf + noise
        row = []
        for cit in cit_list:
            out = run_block(ref, [surv], fs, taps=K, cit_s=cit, **kw)[0]
            row.append("%.1f" % depth_db(interf, noise, out))
        print("| %d | " % K + " | ".join(row) + " |")
        sys.stdout.flush()


def table_notch(ref, fs, cit_list, dopplers, rng, taps=16, tau=4, echo_db=-40.0, **kw):
    print("\n## Doppler notch: loss (dB) of an echo at delay %d samples, %g dB below the direct path,"
          " at its CAF cell (0.5 s window)" % (tau, echo_db))
    print("| f_D (Hz) \\ T_c (s) | " + " | ".join("%g" % c for c in cit_list) + " |")
    print("|---" * (len(cit_list) + 1) + "|")
    n = len(ref)
    a, b = int(0.25 * fs), int(0.75 * fs)
    interf = clutter(ref, taps, rng)
    nidx = np.arange(n)
    echoes = [10 ** (echo_db / 20) * delayed(ref, tau) * np.exp(2j * np.pi * f * nidx / fs) for f in dopplers]
    noises = [noise_like(interf, DNR_DB, rng) for _ in dopplers]
    losses = np.zeros((len(dopplers), len(cit_list)))
    for ci, cit in enumerate(cit_list):
        # one surveillance channel per Doppler: the channels share the reference, not the echo
        outs = run_block(ref, [interf + e + w for e, w in zip(echoes, noises)], fs, taps=taps, cit_s=cit, **kw)
        for fi, f in enumerate(dopplers):
            before = abs(caf_cell(echoes[fi], ref, tau, f, fs, a, b)) ** 2
            after = abs(caf_cell(outs[fi], ref, tau, f, fs, a, b)) ** 2
            losses[fi, ci] = 10 * np.log10(before / after)
    for fi, f in enumerate(dopplers):
        print("| %g | " % f + " | ".join("%.1f" % v for v in losses[fi]) + " |")
    f3 = []
    for ci in range(len(cit_list)):
        l = losses[:, ci]
        above = np.where(l > 3.0)[0]
        if len(above) == 0:
            f3.append("< %g" % dopplers[0])
            continue
        i = above[-1]
        if i + 1 >= len(dopplers):
            f3.append("> %g" % dopplers[-1])
            continue
        # interpolate in log f between the last point above and the next one
        x0, x1 = np.log(dopplers[i]), np.log(dopplers[i + 1])
        y0, y1 = l[i], l[i + 1]
        f3.append("%.2g" % np.exp(x0 + (3.0 - y0) * (x1 - x0) / (y1 - y0)))
    print("| **3 dB notch edge (Hz)** | " + " | ".join(f3) + " |")
    print("| T_c * f_3dB | " + " | ".join(
        ("%.2f" % (float(v) * c)) if v[0] not in "<>" else "-" for v, c in zip(f3, cit_list)) + " |")
    sys.stdout.flush()


def throughput(fs, seconds, M=1, **kw):
    rng = np.random.default_rng(1)
    n = int(fs)
    ref = ofdm(n, rng).astype(np.complex64)
    surv = (clutter(ref, kw.get("taps", 16), rng) + noise_like(ref, DNR_DB, rng)).astype(np.complex64)
    canc = bistatic.multicit_canceller(fs, M, **kw)
    tb = gr.top_block()
    total = int(seconds * fs)
    src0 = blocks.vector_source_c(ref.tolist(), True)
    tb.connect(src0, blocks.head(gr.sizeof_gr_complex, total), (canc, 0))
    tb.connect((canc, 0), blocks.null_sink(gr.sizeof_gr_complex))
    for m in range(M):
        s = blocks.vector_source_c(surv.tolist(), True)
        tb.connect(s, blocks.head(gr.sizeof_gr_complex, total), (canc, m + 1))
        tb.connect((canc, m + 1), blocks.null_sink(gr.sizeof_gr_complex))
    t0 = time.time()
    tb.run()
    wall = time.time() - t0
    work_ns = canc.pc_work_time_total()
    return total / (work_ns * 1e-9) / 1e6 if work_ns > 0 else float("nan"), total / wall / 1e6


def main():
    quick = "--quick" in sys.argv
    rng = np.random.default_rng(2026)
    print("# Multi-CIT canceller figures (gr-bistatic), VOLK machine: %s" %
          os.environ.get("VOLK_GENERIC", "best available (VOLK_GENERIC unset)"))
    d = bistatic.multicit_canceller(FS)
    print("defaults: taps=%d cit_s=%g doppler_taps=%d regularization=%g estimation_decimation=%d" %
          (d.taps(), d.cit_s(), d.doppler_taps(), d.regularization(), d.estimation_decimation()))
    n = int(1.0 * FS)
    ref = ofdm(n, rng)
    cits = [0.01, 0.025, 0.05, 0.1, 0.25]
    table_depth(ref, FS, [4, 8, 16, 32] if not quick else [16], cits if not quick else [0.1],
                "synthetic LTE-like OFDM, 2.5 MS/s, 1 s", rng)
    cap = load_capture().astype(complex)
    table_depth(cap, 1.92e6, [8, 16] if not quick else [16], [0.025, 0.1, 0.25] if not quick else [0.1],
                "real LTE capture f1860_s1.92_g0_1s_strong.bin, 1.92 MS/s, 1 s", rng)
    print("\n## Regularization (fraction of the mean diagonal), K=16, T_c=0.1 s: depth (dB)")
    regs = [0.0, 1e-6, 1e-4, 1e-3, 1e-2]
    print("| reference | " + " | ".join("%g" % r for r in regs) + " |")
    print("|---" * (len(regs) + 1) + "|")
    for label, x, fs in [("synthetic OFDM 2.5 MS/s", ref, FS), ("real capture 1.92 MS/s", cap, 1.92e6)]:
        interf = clutter(x, 16, rng)
        noise = noise_like(interf, DNR_DB, rng)
        row = []
        for r in regs:
            out = run_block(x, [interf + noise], fs, taps=16, cit_s=0.1, regularization=r)[0]
            row.append("%.1f" % depth_db(interf, noise, out))
        print("| %s | " % label + " | ".join(row) + " |")
    print("\n## Decimated estimation, synthetic, K=16, T_c=0.1 s: depth (dB)")
    interf = clutter(ref, 16, rng)
    noise = noise_like(interf, DNR_DB, rng)
    print("| estimation_decimation | 1 | 2 | 4 | 8 | 16 |")
    print("|---|---|---|---|---|---|")
    row = []
    for dec in [1, 2, 4, 8, 16]:
        out = run_block(ref, [interf + noise], FS, taps=16, cit_s=0.1, estimation_decimation=dec)[0]
        row.append("%.1f" % depth_db(interf, noise, out))
    print("| depth | " + " | ".join(row) + " |")
    dopplers = [0.25, 0.5, 0.75, 1, 1.5, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64]
    table_notch(ref, FS, cits if not quick else [0.1], dopplers if not quick else [1, 2, 4, 8], rng)
    print("\n## Throughput, 2.5 MS/s, M=1, work() thread CPU time (flowgraph wall rate in brackets)")
    print("| K | T_c (s) | estimation_decimation | MS/s | x real time |")
    print("|---|---|---|---|---|")
    secs = 8.0 if not quick else 2.0
    cases = [(d.taps(), d.cit_s(), d.estimation_decimation())]
    if not quick:
        cases += [(16, 0.1, 1), (16, 0.1, 4), (16, 0.1, 8), (8, 0.1, 8), (32, 0.1, 8), (16, 0.05, 8)]
    for K, cit, dec in cases:
        best = (0, 0)
        for _ in range(2):  # best of two: the machine is shared
            r = throughput(FS, secs, taps=K, cit_s=cit, estimation_decimation=dec)
            best = max(best, r)
        print("| %d | %g | %d | %.0f (%.0f) | %.0f |" % (K, cit, dec, best[0], best[1], best[0] * 1e6 / FS))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
