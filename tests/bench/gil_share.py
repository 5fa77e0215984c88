#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Where one receiver's scene synthesis spends its CPU, and how much of it holds the GIL:
ReceiverSynth.generate chunk after chunk with the thread's CPU clock read around the calls
that release the GIL (the C++ echo kernel echo_synth.add; the static paths' matrix product,
OpenBLAS). The rest is the GIL-bound share (an upper bound: numpy's ufunc loops over
65536-sample arrays release it too, the Python between them does not). Thread CPU time, so
the machine's load barely moves it.

    PYTHONPATH=build/test_modules /usr/bin/python3 tests/bench/gil_share.py [--kernel cxx|numpy]
        [--elements 2] [--rate 1.92e6] [--period-s 1.0|0] [--seconds 10]
"""
import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from gnuradio.bistatic import scene


class _Timed:
    def __init__(self, fn):
        self.fn, self.cpu_s = fn, 0.0

    def __call__(self, *a, **k):
        t = time.thread_time()
        try:
            return self.fn(*a, **k)
        finally:
            self.cpu_s += time.thread_time() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kernel", default="cxx", choices=("cxx", "numpy"))
    ap.add_argument("--elements", type=int, default=2)
    ap.add_argument("--rate", type=float, default=1.92e6)
    ap.add_argument("--period-s", type=float, default=1.0, help="0: none (simulate's path)")
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds")
    args = ap.parse_args()
    sc = scene.preset_scene("u-shape", elements=args.elements)
    syn = scene.ReceiverSynth(sc, 0, args.rate, 1, period_s=args.period_s or None,
                              echo_kernel=args.kernel)
    syn.generate(syn.CHUNK)
    kern = None
    if syn._kernel is not None:
        class _Proxy:
            add = _Timed(syn._kernel.add)
        kern, syn._kernel = _Proxy.add, _Proxy()
    # the matrix product inside _filter releases the GIL (its strided copy is numpy's too)
    matmul = _Timed(lambda a, b: a @ b)

    def _filter(x_rot, taps):
        from numpy.lib.stride_tricks import as_strided
        import numpy as np
        L = syn.num_taps
        n = len(x_rot) - (L - 1)
        view = np.ascontiguousarray(as_strided(x_rot, (L, n), (x_rot.itemsize, x_rot.itemsize),
                                               writeable=False))
        return matmul(np.ascontiguousarray(taps[::-1].T, np.complex64), view)
    syn._filter = _filter
    chunks = max(1, int(args.seconds * args.rate / syn.CHUNK))
    t0 = time.thread_time()
    for _ in range(chunks):
        syn.generate(syn.CHUNK)
    total = time.thread_time() - t0
    sim_s = chunks * syn.CHUNK / args.rate
    free = (kern.cpu_s if kern else 0.0) + matmul.cpu_s
    print(f"gil_share kernel={args.kernel} M={args.elements} fs={args.rate:g} "
          f"period_s={args.period_s:g}: CPU s per simulated s {total / sim_s:.3f} = echo kernel "
          f"{(kern.cpu_s if kern else 0) / sim_s:.3f} + static FIR product "
          f"{matmul.cpu_s / sim_s:.3f} (both without the GIL) + the rest "
          f"{(total - free) / sim_s:.3f}; GIL-bound share at most {(total - free) / total:.2f}; "
          f"load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
