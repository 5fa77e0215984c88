#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Throughput of the receiver core: canceller, detector, chain (see README.md).

Single core, 2.5 MS/s, the blocks' default parameters, M = 1. Ours (GNU Radio
flowgraphs of the C++ blocks, VOLK not forced generic) against a straightforward
numpy implementation (reference_numpy.py) and pyapril 1.7.6. The last line of
the output is ``chain_realtime_factor=<x real time of our GR chain>``.
"""

import os
import sys

# Before numpy is imported: one BLAS/OpenMP thread, VOLK free to pick its kernels,
# and this process (so every GR scheduler thread it starts) on one CPU.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.pop("VOLK_GENERIC", None)
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import argparse
import atexit
import json
import math
import platform
import re
import resource
import signal
import subprocess
import threading
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True      # keep the source tree clean
sys.path.insert(0, HERE)
import reference_numpy as ref_np  # noqa: E402

SAMPLE_RATE_HZ = 2.5e6
NUM_SURVEILLANCE = 1
REAL_TIME_SPS = SAMPLE_RATE_HZ
RUN_TIMEOUT_S = 90.0
ON_CPU = []     # share of wall time on CPU of every best run (busy-machine warning)

# Synthetic scene (noise power 1): direct path 50 dB over noise, static clutter,
# one moving echo. base_s * ECHO_DOPPLER_HZ is an integer so the tiled file is
# phase-continuous.
BASE_S = 5.0
DIRECT_TO_NOISE_DB = 50.0
CLUTTER = ((1, -12.0), (3, -20.0))          # (delay samples, dB re direct path)
ECHO_DOPPLER_HZ = 36.6                      # between bins (2 Hz apart)
ECHO_TO_NOISE_DB = -15.0                    # before integration (+61 dB in 0.5 s)

# Names under which the blocks may expose their parameters (getter or make() keyword).
CANCELLER_NAMES = {
    "taps": ("taps", "num_taps", "k", "K", "delay_taps"),
    "sub_cit_s": ("sub_cit_s", "subcit_s", "sub_cit_duration_s", "cit_s", "segment_s", "t_c_s"),
    "doppler_taps": ("doppler_taps", "num_doppler_taps", "p", "P"),
    "regularization": ("regularization", "regularisation", "diagonal_loading", "reg"),
    "estimation_decimation": ("estimation_decimation", "estimate_decimation", "decimation",
                              "est_decimation", "estimation_stride"),
}
DETECTOR_NAMES = {
    "window_s": ("window_s", "cit_s"),
    "hop_s": ("hop_s",),
    "max_doppler_hz": ("max_doppler_hz", "doppler_span_hz", "f_max_hz"),
    "delay_bins": ("delay_bins", "num_delay_bins", "max_delay_samples", "delays", "num_delays"),
    # not "decimation": the detector is a sync_decimator, whose decimation() is the hop
    "decimation": ("doppler_decimation", "product_decimation", "caf_decimation"),
    "gamma": ("gamma", "threshold_gamma", "threshold_factor"),
    "cells": ("cfar_cells", "cells", "reference_cells", "num_cells", "p_cells", "window_cells"),
    "guard": ("guard_cells", "guard", "cfar_guard", "num_guard"),
}
# Used only when the block exposes nothing (said so in the printout).
CANCELLER_FALLBACK = {"taps": 16, "sub_cit_s": 0.1, "doppler_taps": 0,
                      "regularization": 1e-6, "estimation_decimation": 1}
DETECTOR_FALLBACK = {"window_s": 0.5, "hop_s": 0.05, "max_doppler_hz": 200.0,
                     "delay_bins": 16, "decimation": None, "gamma": 4.0, "cells": 5, "guard": 1}


def parse_args():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--test-modules", default=os.environ.get("BISTATIC_TEST_MODULES", ""),
                   help="a build tree's test_modules (or the build tree itself) to import "
                        "gnuradio.bistatic from before install (env BISTATIC_TEST_MODULES); "
                        "default: the installed module")
    p.add_argument("--signal-s", type=float, default=40.0,
                   help="seconds of signal per GR run (shortened if a stage is slow)")
    p.add_argument("--numpy-s", type=float, default=2.0,
                   help="seconds of signal for the numpy canceller runs")
    p.add_argument("--numpy-windows", type=int, default=10,
                   help="CAF windows (hops) for the numpy detector runs")
    p.add_argument("--pyapril-s", type=float, default=0.5,
                   help="seconds of signal for the pyapril canceller runs")
    p.add_argument("--pyapril-windows", type=int, default=2,
                   help="CAF windows (hops) for the pyapril detector runs")
    p.add_argument("--repeats", type=int, default=3, help="runs per measurement, best kept")
    p.add_argument("--data-dir", default="/dev/shm" if os.path.isdir("/dev/shm") else "/tmp")
    p.add_argument("--skip-gr", action="store_true", help="numpy and pyapril only")
    p.add_argument("--skip-pyapril", action="store_true")
    p.add_argument("--cpu", type=int, default=0, help="CPU to pin to")
    p.add_argument("--buffer-items", type=int, default=1 << 18,
                   help="min output buffer (items) of the harness's file sources, as large "
                        "as our blocks' own (0: GNU Radio's default)")
    # internal: one GR measurement in a child process (see gr_child)
    p.add_argument("--gr-child", default="", help=argparse.SUPPRESS)
    p.add_argument("--gr-items", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--gr-files", default="", help=argparse.SUPPRESS)
    return p.parse_args()


def use_test_modules(path):
    if not path:
        return
    if os.path.isdir(os.path.join(path, "test_modules")):
        path = os.path.join(path, "test_modules")
    if not os.path.isdir(os.path.join(path, "gnuradio", "bistatic")):
        sys.exit(f"bench: {path} holds no gnuradio/bistatic (not a build tree's test_modules)")
    sys.path.insert(0, os.path.abspath(path))


def pin(cpu):
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError) as e:
        print(f"# warning: could not pin to CPU {cpu}: {e}")


def machine_lines():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        volk = subprocess.run(["volk-config-info", "--machine"], capture_output=True,
                              text=True, timeout=20).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        volk = "volk-config-info not found"
    volk_cfg = os.path.expanduser("~/.volk/volk_config")
    volk_prof = "volk_profile config present" if os.path.exists(volk_cfg) else "no volk_profile config"
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return [f"# cpu: {cpu} ({os.cpu_count()} logical CPUs, pinned to CPU {sorted(os.sched_getaffinity(0))})",
            f"# volk machine: {volk} ({volk_prof}); VOLK_GENERIC unset",
            f"# python {platform.python_version()}, numpy {np.__version__}, load average {load}"]


# ----------------------------------------------------------------- signals

def lte_like_ofdm(n, rng, n_fft=256, cp=18, used=150):
    """OFDM at 2.5 MS/s: 9.77 kHz subcarriers, 150 used (about 1.46 MHz), DC empty,
    QPSK data, a fixed pilot comb on every 6th subcarrier of every 7th symbol;
    unit power, complex64."""
    sym_len = n_fft + cp
    n_sym = -(-n // sym_len)
    half = used // 2
    carriers = np.r_[1:half + 1, n_fft - half:n_fft]
    qpsk = (rng.integers(0, 2, (n_sym, used)) * 2 - 1
            + 1j * (rng.integers(0, 2, (n_sym, used)) * 2 - 1)) / math.sqrt(2)
    pilots = np.exp(1j * np.pi / 4 * (np.arange(0, used, 6) % 8))
    qpsk[::7, ::6] = pilots
    out = np.empty(n_sym * sym_len, dtype=np.complex64)
    chunk = 8192
    for s0 in range(0, n_sym, chunk):
        grid = np.zeros((min(chunk, n_sym - s0), n_fft), dtype=np.complex128)
        grid[:, carriers] = qpsk[s0:s0 + chunk]
        t = np.fft.ifft(grid, axis=1) * math.sqrt(n_fft * n_fft / used)
        out[s0 * sym_len:(s0 + len(grid)) * sym_len] = np.concatenate([t[:, -cp:], t], axis=1).ravel()
    return out[:n]


def make_scene(n, rng, echo_delay):
    """Reference, surveillance (direct + clutter + echo + noise), and the
    'ideally cleaned' surveillance (echo + noise) that feeds the detector alone."""
    ref = lte_like_ofdm(n, rng)
    noise = ((rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2)).astype(np.complex64)
    t_s = np.arange(n) / SAMPLE_RATE_HZ
    echo = (10 ** (ECHO_TO_NOISE_DB / 20) * np.roll(ref, echo_delay)
            * np.exp(2j * np.pi * ECHO_DOPPLER_HZ * t_s)).astype(np.complex64)
    clean = echo + noise
    direct = 10 ** (DIRECT_TO_NOISE_DB / 20)
    surv = clean + direct * ref
    for delay, rel_db in CLUTTER:
        surv += (direct * 10 ** (rel_db / 20) * np.exp(1j * delay)) * np.roll(ref, delay)
    return ref, surv.astype(np.complex64), clean


def remove_stale_files(data_dir):
    """Files left by a benchmark that was killed (its pid is gone)."""
    for name in os.listdir(data_dir):
        m = re.fullmatch(r"gr-bistatic-bench-(\d+)-\w+\.c64", name)
        if m and not os.path.exists(f"/proc/{m.group(1)}"):
            os.remove(os.path.join(data_dir, name))


def write_tiled(path, base, n_items):
    """Write ``base`` repeatedly to ``path`` until it holds n_items items."""
    with open(path, "wb") as f:
        left = n_items
        while left > 0:
            part = base[:min(left, len(base))]
            part.tofile(f)
            left -= len(part)


# ----------------------------------------------------------------- parameters

def _parse_make_defaults(doc):
    """Keyword defaults from a pybind11 signature in a docstring."""
    out = {}
    if not doc:
        return out
    for name, val in re.findall(r"(\w+)\s*:\s*[\w.\[\], ]+?\s*=\s*([^,)\s]+)", doc.split("\n\n")[0]):
        try:
            out[name] = float(val) if re.search(r"[.eE]", val) else int(val)
        except ValueError:
            if val in ("True", "False"):
                out[name] = val == "True"
    return out


def discover(blk, cls, names, fallback):
    """Parameter values of a default-constructed block: from its getters, else from the
    make() defaults in its binding's docstring, else ``fallback`` (marked assumed)."""
    docs = {}
    for obj in (getattr(cls, "__init__", None), getattr(cls, "make", None), cls):
        docs.update(_parse_make_defaults(getattr(obj, "__doc__", "") or ""))
    values, source = {}, {}
    for key, candidates in names.items():
        for name in candidates:
            attr = getattr(blk, name, None)
            if callable(attr):
                try:
                    v = attr()
                except TypeError:
                    continue
                if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
                    values[key], source[key] = v, f"{name}()"
                    break
            if name in docs:
                values[key], source[key] = docs[name], f"make({name}=...)"
                break
        else:
            values[key], source[key] = fallback[key], "assumed"
    return values, source


def pick_decimation(n_win, n_hop, max_doppler_hz):
    """Largest block-sum factor that divides window and hop and keeps the decimated
    rate at >= 4 f_max (the span sits in the inner half of the decimated band)."""
    qmax = int(SAMPLE_RATE_HZ // (4 * max_doppler_hz))
    g = math.gcd(n_win, n_hop)
    return max(q for q in range(1, qmax + 1) if g % q == 0)


# ----------------------------------------------------------------- timing helpers

def best_of(fn, repeats):
    """(best wall s, all wall s, last result); the best run's share of time on CPU
    is in best_of.on_cpu (below ~90%: the machine was busy)."""
    times, cpus = [], []
    result = None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    i = int(np.argmin(times))
    best_of.on_cpu = cpus[i] / times[i]
    ON_CPU.append(best_of.on_cpu)
    return times[i], times, result


def fmt_runs(times):
    return ", ".join(f"{t:.2f}" for t in times) + f" s (best on CPU {best_of.on_cpu:.0%})"


# ----------------------------------------------------------------- GNU Radio

def _cpu_s():
    """CPU time of this process, all threads (user + system), s."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class GrBench:
    def __init__(self, bistatic, files, buffer_items=0):
        from gnuradio import gr, blocks
        self.gr, self.blocks, self.bistatic = gr, blocks, bistatic
        self.files, self.buffer_items = files, buffer_items

    def build(self, stage, n_items):
        """Flowgraph of one stage; returns (tb, sinks, {role: [blocks]})."""
        gr, blocks, bistatic = self.gr, self.blocks, self.bistatic
        tb = gr.top_block()
        c = gr.sizeof_gr_complex
        ref = blocks.file_source(c, self.files["ref"], False, 0, n_items)
        surv = blocks.file_source(c, self.files["clean" if stage == "detector" else "surv"],
                                  False, 0, n_items)
        roles = {"sources/sinks": [ref, surv]}
        sinks = {}
        canc = det = None
        if stage in ("canceller", "chain"):
            canc = bistatic.multicit_canceller(SAMPLE_RATE_HZ, NUM_SURVEILLANCE)
            roles["canceller"] = [canc]
            tb.connect(ref, (canc, 0))
            tb.connect(surv, (canc, 1))
        if stage in ("detector", "chain"):
            det = bistatic.caf_detector(SAMPLE_RATE_HZ, NUM_SURVEILLANCE)
            roles["detector"] = [det]
            a, b = ((canc, 0), (canc, 1)) if canc is not None else (ref, surv)
            tb.connect(a, (det, 0))
            tb.connect(b, (det, 1))
            sinks["raster"] = blocks.null_sink(det.output_signature().sizeof_stream_item(0))
            tb.connect(det, sinks["raster"])
            sinks["msgs"] = blocks.message_debug()
            tb.msg_connect((det, "detections"), (sinks["msgs"], "store"))
        else:
            outs = [(canc, i) for i in range(1 + NUM_SURVEILLANCE)] if canc is not None else [ref, surv]
            for i, o in enumerate(outs):
                sinks[i] = blocks.null_sink(c)
                tb.connect(o, sinks[i])
        roles["sources/sinks"] += [v for k, v in sinks.items() if k != "msgs"]
        if self.buffer_items:
            for blk in [ref, surv]:
                blk.set_min_output_buffer(self.buffer_items)
        return tb, sinks, roles

    def run(self, stage, n_items):
        tb, sinks, roles = self.build(stage, n_items)
        c0, t0 = _cpu_s(), time.perf_counter()
        tb.start()
        # a block that throws leaves the flowgraph hanging: wait with a deadline
        waiter = threading.Thread(target=tb.wait, daemon=True)
        waiter.start()
        waiter.join(RUN_TIMEOUT_S)
        dt, cpu = time.perf_counter() - t0, _cpu_s() - c0
        if waiter.is_alive():
            tb.stop()
            waiter.join(10)
            raise RuntimeError(f"{stage} flowgraph did not finish within {RUN_TIMEOUT_S:g} s")
        # time inside work() per role (GR performance counters, ns), the rest is scheduling
        work = {role: sum(b.pc_work_time_total() for b in blks) / 1e9 for role, blks in roles.items()}
        return dt, cpu, work, sinks

    def measure(self, stage, max_items, repeats):
        """Warm-up run, then ``repeats`` timed runs; returns a JSON-able dict."""
        # 2 s warm-up: page cache, FFTW plans, and a rate estimate to size the runs
        warm_items = int(2 * SAMPLE_RATE_HZ)
        dt, _, _, _ = self.run(stage, warm_items)
        # at most ~12 s wall per run, never below 5 s of signal
        n_items = int(min(max_items, max(5 * SAMPLE_RATE_HZ, warm_items / dt * 12.0)))
        runs, sinks = [], None
        for _ in range(repeats):
            dt, cpu, work, sinks = self.run(stage, n_items)
            runs.append({"wall_s": dt, "cpu_s": cpu, "work_s": work})
        out = {"stage": stage, "n_items": n_items, "times": [r["wall_s"] for r in runs],
               "best": min(runs, key=lambda r: r["wall_s"])}
        if "raster" in sinks:
            out.update(count_detections(sinks))
        return out


def count_detections(sinks):
    """Sanity of the last run: hops produced, how often the echo was found (not a test)."""
    from gnuradio.bistatic import detection
    msgs = sinks["msgs"]
    out = {"vectors": int(sinks["raster"].nitems_read(0)), "messages": int(msgs.num_messages()),
           "valid": 0, "echo_found": 0, "undecodable": 0}
    for i in range(out["messages"]):
        try:
            d = detection.from_pmt(msgs.get_message(i))
        except ValueError:
            out["undecodable"] += 1
            continue
        if d.valid:
            out["valid"] += 1
            out["echo_found"] += int(np.any(np.abs(d.doppler_hz - ECHO_DOPPLER_HZ) < 1.0))
    return out


def gr_child(args):
    """Runs in a child process, so that a block that crashes cannot take the
    numpy/pyapril figures with it. Prints one line 'GR_RESULT <json>'."""
    os.environ["GR_CONF_PERFCOUNTERS_ON"] = "True"       # per-block work time
    os.environ["GR_CONF_PERFCOUNTERS_EXPORT"] = "False"
    from gnuradio import bistatic
    if args.gr_child == "params":
        canc = bistatic.multicit_canceller(SAMPLE_RATE_HZ, NUM_SURVEILLANCE)
        det = bistatic.caf_detector(SAMPLE_RATE_HZ, NUM_SURVEILLANCE)
        cp, cs = discover(canc, type(canc), CANCELLER_NAMES, CANCELLER_FALLBACK)
        dp, ds = discover(det, type(det), DETECTOR_NAMES, DETECTOR_FALLBACK)
        if callable(getattr(det, "decimated_rate_hz", None)):
            dp["decimation"] = int(round(SAMPLE_RATE_HZ / det.decimated_rate_hz()))
            ds["decimation"] = "fs/decimated_rate_hz()"
        result = {"module": os.path.dirname(bistatic.__file__), "cp": cp, "cs": cs, "dp": dp, "ds": ds}
    else:
        files = dict(zip(("ref", "surv", "clean"), args.gr_files.split(",")))
        result = GrBench(bistatic, files, args.buffer_items).measure(args.gr_child, args.gr_items,
                                                                     args.repeats)
    print("GR_RESULT " + json.dumps(result, default=float), flush=True)
    return 0


def run_gr_child(args, what, extra=(), timeout_s=300):
    """(result dict, None) or (None, one-line error) from a gr_child process."""
    cmd = [sys.executable, os.path.abspath(__file__), "--gr-child", what, "--repeats",
           str(args.repeats), "--cpu", str(args.cpu), "--buffer-items", str(args.buffer_items), *extra]
    if args.test_modules:
        cmd += ["--test-modules", args.test_modules]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {timeout_s} s"
    for line in p.stdout.splitlines():
        if line.startswith("GR_RESULT "):
            return json.loads(line[len("GR_RESULT "):]), None
    noise = ("buffer_double_mapped", "allocate_buffer")
    tail = [ln for ln in p.stderr.strip().splitlines() if not any(n in ln for n in noise)][-1:]
    why = f"signal {-p.returncode}" if p.returncode < 0 else f"exit {p.returncode}"
    return None, f"{why}{': ' + tail[0].strip() if tail else ''}"


# ----------------------------------------------------------------- pyapril

def pyapril_canceller(cc, ref, surv, taps, sub_cit_s, doppler_taps):
    n_seg = int(round(sub_cit_s * SAMPLE_RATE_HZ))
    batches = len(ref) // n_seg
    n = batches * n_seg
    # pyapril's Doppler unit is fs/(2N): p/T_c Hz is index 2*p*batches
    subspace = [[0, k] for k in range(taps)]
    for p in range(1, doppler_taps + 1):
        for sign in (1, -1):
            subspace += [[sign * 2 * p * batches, k] for k in range(taps)]
    return cc.ECAS(ref[:n], surv[:n], subspace, batches, 0)


def pyapril_caf(det_mod, ref, surv, n_win, n_hop, windows, max_doppler_hz, delay_bins):
    n_use = n_win - n_win % delay_bins     # cc_detector_ons needs N % r_max == 0
    rows = []
    for h in range(windows):
        a = h * n_hop
        mx = det_mod.cc_detector_ons(ref[a:a + n_use], surv[a:a + n_use], SAMPLE_RATE_HZ,
                                     max_doppler_hz, delay_bins)
        rows.append(np.abs(mx).max(axis=1))
    step_hz = SAMPLE_RATE_HZ / (2 * n_use)                 # its Doppler grid (2x zero padding)
    half = int(max_doppler_hz / step_hz)
    return np.arange(-half, half + 1) * step_hz, np.array(rows)


# ----------------------------------------------------------------- main

def main():
    t_start = time.perf_counter()
    args = parse_args()
    if args.gr_child:
        use_test_modules(args.test_modules)
        pin(args.cpu)
        return gr_child(args)
    pin(args.cpu)

    def log(s):
        print(s, flush=True)

    log("# gr-bistatic benchmark: single core, %.1f MS/s, M = %d, best of %d"
        % (SAMPLE_RATE_HZ / 1e6, NUM_SURVEILLANCE, args.repeats))
    for s in machine_lines():
        log(s)

    # --- our blocks, constructed with their defaults (in a child process): parameters
    gr_error = "skipped (--skip-gr)" if args.skip_gr else None
    params = None
    if not args.skip_gr:
        params, gr_error = run_gr_child(args, "params", timeout_s=120)
        if params is None:
            gr_error = f"blocks not available: {gr_error}"
            log(f"# GR {gr_error}; GR rows skipped")
        else:
            log(f"# module: {params['module']}")
    if params is not None:
        cp, cs, dp, ds = params["cp"], params["cs"], params["dp"], params["ds"]
    else:
        cp, cs = dict(CANCELLER_FALLBACK), {k: "assumed" for k in CANCELLER_FALLBACK}
        dp, ds = dict(DETECTOR_FALLBACK), {k: "assumed" for k in DETECTOR_FALLBACK}
    taps, sub_cit_s = int(cp["taps"]), float(cp["sub_cit_s"])
    doppler_taps = int(cp["doppler_taps"])
    est_dec = max(1, int(cp["estimation_decimation"] or 1))
    window_s, hop_s = float(dp["window_s"]), float(dp["hop_s"])
    max_doppler_hz, delay_bins = float(dp["max_doppler_hz"]), int(dp["delay_bins"])
    n_win, n_hop = int(round(window_s * SAMPLE_RATE_HZ)), int(round(hop_s * SAMPLE_RATE_HZ))
    if dp["decimation"] and n_win % int(dp["decimation"]) == 0:
        q = int(dp["decimation"])
    else:
        q, ds["decimation"] = pick_decimation(n_win, n_hop, max_doppler_hz), "numpy's choice"
    log("# canceller parameters: " + ", ".join(f"{k}={cp[k]} [{cs[k]}]" for k in cp))
    log("# detector parameters: " + ", ".join(f"{k}={dp[k]} [{ds[k]}]" for k in dp if k != "decimation")
        + f", decimation={q} [{ds['decimation']}]")

    # --- signals
    rng = np.random.default_rng(20260)
    base_n = int(BASE_S * SAMPLE_RATE_HZ)
    echo_delay = max(0, min(2, delay_bins - 1))
    t0 = time.perf_counter()
    ref, surv, clean = make_scene(base_n, rng, echo_delay)
    log(f"# scene: LTE-like OFDM reference, direct path {DIRECT_TO_NOISE_DB:g} dB over noise, "
        f"clutter at delays {[c[0] for c in CLUTTER]}, echo {ECHO_TO_NOISE_DB:g} dB re noise at "
        f"{ECHO_DOPPLER_HZ:g} Hz / {echo_delay} samples; {BASE_S:g} s generated in "
        f"{time.perf_counter() - t0:.1f} s")

    rows = []   # (stage, implementation, samples per second, note)

    # --- GR flowgraphs, each stage in its own child process
    gr_rates, gr_errors = {}, {}
    if params is not None:
        max_items = int(args.signal_s * SAMPLE_RATE_HZ)
        files = {k: os.path.join(args.data_dir, f"gr-bistatic-bench-{os.getpid()}-{k}.c64")
                 for k in ("ref", "surv", "clean")}
        remove_stale_files(args.data_dir)
        atexit.register(lambda: [os.path.exists(p) and os.remove(p) for p in files.values()])
        # SIGTERM/SIGHUP (timeout, closed terminal) still remove the files via atexit
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, lambda *_: sys.exit(1))
        t0 = time.perf_counter()
        for k, arr in (("ref", ref), ("surv", surv), ("clean", clean)):
            write_tiled(files[k], arr, max_items)
        log(f"# wrote {len(files)} x {args.signal_s:g} s to {args.data_dir} "
            f"in {time.perf_counter() - t0:.1f} s (read by file_source, no repeat/head)")
        extra = ["--gr-items", str(max_items), "--gr-files",
                 ",".join(files[k] for k in ("ref", "surv", "clean"))]
        for stage in ("sources", "canceller", "detector", "chain"):
            res, err = run_gr_child(args, stage, extra)
            if res is None:
                gr_errors[stage] = f"failed: {err}"
                log(f"# gr {stage} failed: {err}")
                continue
            best = res["best"]
            rate = res["n_items"] / best["wall_s"]
            ON_CPU.append(best["cpu_s"] / best["wall_s"])
            split = ", ".join(f"{k} {v:.2f}" for k, v in best["work_s"].items())
            log(f"# gr {stage}: {res['n_items'] / SAMPLE_RATE_HZ:.1f} s of signal per run, runs "
                + ", ".join(f"{t:.2f}" for t in res["times"]) + " s; best: on CPU "
                f"{best['cpu_s'] / best['wall_s']:.0%} of wall, in work(): {split} s, "
                f"scheduler/rest {best['wall_s'] - sum(best['work_s'].values()):.2f} s")
            ours_s = sum(v for k, v in best["work_s"].items() if k != "sources/sinks")
            if ours_s > 0:
                log(f"#   our block(s) alone (their work() time): {res['n_items'] / ours_s / 1e6:.1f} MS/s"
                    f" = {res['n_items'] / ours_s / REAL_TIME_SPS:.1f} x real time")
            if "vectors" in res:
                log(f"#   last run: {res['vectors']} raster vectors, {res['messages']} messages, "
                    f"{res['valid']} valid, echo ({ECHO_DOPPLER_HZ:g} Hz +-1) detected in "
                    f"{res['echo_found']}")
            if stage == "sources":
                log(f"# gr file sources + null sinks alone (2 channels; part of every GR figure): "
                    f"{rate / 1e6:.1f} MS/s")
                continue
            gr_rates[stage] = rate
            rows.append((stage, "gr-bistatic (GR flowgraph)", rate, "", ON_CPU[-1]))

    # --- numpy
    n_np = min(base_n, int(args.numpy_s * SAMPLE_RATE_HZ))
    t_c, times, cleaned = best_of(lambda: ref_np.eca_b(ref[:n_np], surv[:n_np], SAMPLE_RATE_HZ, taps,
                                                        sub_cit_s, doppler_taps, float(cp["regularization"]),
                                                        est_dec), args.repeats)
    depth = 10 * np.log10(np.mean(np.abs(surv[:n_np]) ** 2) / np.mean(np.abs(cleaned) ** 2))
    log(f"# numpy canceller: {n_np / SAMPLE_RATE_HZ:g} s of signal, runs "
        f"{fmt_runs(times)}, power removed {depth:.1f} dB")
    rows.append(("canceller", "numpy ECA-B", n_np / t_c, "", ON_CPU[-1]))

    n_windows = args.numpy_windows
    n_det = n_win + (n_windows - 1) * n_hop
    t_d, times, (f_hz, caf) = best_of(lambda: ref_np.caf_windows(ref[:n_det], clean[:n_det], SAMPLE_RATE_HZ,
                                                                  window_s, hop_s, max_doppler_hz,
                                                                  delay_bins, q), args.repeats)
    runs, np_det_cpu = fmt_runs(times), ON_CPU[-1]
    t_cfar, _, _ = best_of(lambda: ref_np.adaptive_threshold(caf, float(dp["gamma"]), int(dp["cells"]),
                                                             int(dp["guard"])), args.repeats)
    t_d += t_cfar
    peak = f_hz[np.argmax(caf, axis=1)]
    log(f"# numpy detector: {n_windows} windows, runs {runs} (+{t_cfar * 1e3:.1f} ms threshold); "
        f"CAF peak {np.median(peak):.1f} Hz (echo {ECHO_DOPPLER_HZ:g})")
    rows.append(("detector", "numpy CAF per window", n_windows * n_hop / t_d, "per hop", np_det_cpu))

    # sequential stages on one core: per input sample, the two costs add
    np_chain_sps = 1.0 / (t_c / n_np + t_d / (n_windows * n_hop))
    rows.append(("chain", "numpy", np_chain_sps, "canceller + detector costs",
                 min(rows[-1][4], rows[-2][4])))

    # --- pyapril
    if not args.skip_pyapril:
        try:
            import pyapril.clutterCancellation as pa_cc
            import pyapril.detector as pa_det
            pa_ok = True
        except ImportError as e:
            log(f"# pyapril not importable ({e}); install: /usr/bin/python3 -m pip install "
                "--break-system-packages --no-deps pyapril==1.7.6")
            pa_ok = False
        if pa_ok:
            n_pa = min(base_n, max(int(round(sub_cit_s * SAMPLE_RATE_HZ)),
                                   int(args.pyapril_s * SAMPLE_RATE_HZ)))
            t_pc, times, out = best_of(lambda: pyapril_canceller(pa_cc, ref[:n_pa], surv[:n_pa], taps,
                                                                 sub_cit_s, doppler_taps), args.repeats)
            n_done = len(out)
            depth = 10 * np.log10(np.mean(np.abs(surv[:n_done]) ** 2) / np.mean(np.abs(out) ** 2))
            log(f"# pyapril ECAS (Na=0, i.e. ECA-B): {n_done / SAMPLE_RATE_HZ:g} s of signal, runs "
                f"{fmt_runs(times)}, power removed {depth:.1f} dB")
            pc_sps = n_done / t_pc
            rows.append(("canceller", "pyapril ECAS", pc_sps, "short span", ON_CPU[-1]))
            w = args.pyapril_windows
            t_pd, times, (f_pa, caf_pa) = best_of(lambda: pyapril_caf(pa_det, ref, clean, n_win, n_hop, w,
                                                             max_doppler_hz, delay_bins), args.repeats)
            log(f"# pyapril cc_detector_ons: {w} windows of {window_s:g} s, runs "
                f"{fmt_runs(times)} (scaled: one window per hop); CAF peak "
                f"{np.median(f_pa[np.argmax(caf_pa, axis=1)]):.1f} Hz")
            pd_sps = w * n_hop / t_pd
            rows.append(("detector", "pyapril cc_detector_ons", pd_sps, "per hop, scaled", ON_CPU[-1]))
            rows.append(("chain", "pyapril", 1.0 / (1.0 / pc_sps + 1.0 / pd_sps),
                         "canceller + detector costs", min(rows[-1][4], rows[-2][4])))

    # --- table
    order = {"canceller": 0, "detector": 1, "chain": 2}
    rows.sort(key=lambda r: order[r[0]])
    log("")
    log(f"{'stage':<10} {'implementation':<28} {'MS/s':>9} {'x real time':>12} "
        f"{'ours is x faster':>17} {'on CPU':>7}")
    for stage, impl, sps, note, on_cpu in rows:
        ours = gr_rates.get(stage)
        ratio = f"{ours / sps:17.1f}" if ours else f"{'n/a':>17}"
        log(f"{stage:<10} {impl:<28} {sps / 1e6:9.3f} {sps / REAL_TIME_SPS:12.2f} {ratio} "
            f"{on_cpu:7.0%}" + (f"  ({note})" if note else ""))
    for stage in ("canceller", "detector", "chain"):
        if stage not in gr_rates:
            log(f"{stage:<10} {'gr-bistatic (GR flowgraph)':<28} {'n/a':>9} {'n/a':>12} "
                f"{'':>17}  ({gr_errors.get(stage) or gr_error or 'skipped'})")
    if ON_CPU and min(ON_CPU) < 0.9:
        log(f"# warning: the machine was busy (a best run was on CPU only {min(ON_CPU):.0%} of its "
            "wall time): figures are pessimistic; rerun on an idle machine")
    log(f"# load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; benchmark took "
        f"{time.perf_counter() - t_start:.0f} s")
    chain = gr_rates.get("chain")
    log(f"chain_realtime_factor={chain / REAL_TIME_SPS:.2f}" if chain else "chain_realtime_factor=nan")
    return 0 if chain or args.skip_gr else 1


if __name__ == "__main__":
    sys.exit(main())
