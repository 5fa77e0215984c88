#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Where `gr-bistatic track`'s CPU goes, and what the int16 sample path saves.

    /usr/bin/python3 tests/bench/track_cpu.py SCENARIO.yml            # the replay flowgraph
    /usr/bin/python3 tests/bench/track_cpu.py SCENARIO.yml --chains fc32|sc16

Without --chains: runs the replay flowgraph (what `track` runs, fusion method, known start)
and prints the CPU seconds of every thread, summed per thread name (GNU Radio names a block's
thread after the block), read from /proc/self/task while it runs. With --chains: only the
receivers' chains (SigMF source -> canceller -> detector, each chain's blocks pinned to its own
core), with the samples as complex float or as complex int16 into the canceller (ci16
recordings only), and prints wall and CPU. This VM's speed drifts: compare types interleaved.
"""

import argparse
import glob
import os
import tempfile
import threading
import time

# as the installed gr-bistatic runs (set before numpy loads): BLAS threads would only compete
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def thread_cpu():
    """{thread name: CPU seconds} of this process's live threads."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for task in glob.glob("/proc/self/task/*"):
        try:
            with open(task + "/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(task + "/comm") as f:
                name = f.read().strip()
        except OSError:  # the thread ended meanwhile
            continue
        out[task] = (name, (int(fields[11]) + int(fields[12])) / tick)
    return out


def run_polled(tb):
    """tb.run(), polling every thread's CPU (threads end with the flowgraph); wall, per name."""
    seen = {}
    done = threading.Event()
    t0 = time.monotonic()
    tb.start()
    threading.Thread(target=lambda: (tb.wait(), done.set()), daemon=True).start()
    while not done.is_set():
        seen.update(thread_cpu())
        time.sleep(0.05)
    wall = time.monotonic() - t0
    seen.update(thread_cpu())
    per_name = {}
    for name, cpu in seen.values():
        per_name[name] = per_name.get(name, 0.0) + cpu
    return wall, per_name


def chains(scenario_path, sample_type):
    from gnuradio import blocks, gr
    from gnuradio.bistatic import bistatic_python as cpp, read_scenario, sigmf_source
    scn = read_scenario(scenario_path)
    tb = gr.top_block()
    for i, rx in enumerate(scn.receivers):
        det = cpp.caf_detector(scn.sample_rate_hz, rx["num_elements"], receiver=rx["name"])
        src = sigmf_source(scn.recordings[i], output_type=sample_type,
                           length_multiple=int(round(det.hop_s() * scn.sample_rate_hz)))
        canc = cpp.multicit_canceller(scn.sample_rate_hz, rx["num_elements"],
                                      input_type=sample_type)
        for k in range(rx["num_elements"] + 1):
            tb.connect((src, k), (canc, k), (det, k))
        tb.connect(det, blocks.null_sink(gr.sizeof_float * det.doppler_bins()))
        tb.msg_connect(det, "detections", blocks.message_debug(), "store")
        for blk in (src.source, canc, det):
            blk.set_processor_affinity([i % os.cpu_count()])
    return tb


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenario")
    p.add_argument("--chains", choices=("fc32", "sc16"), default=None)
    a = p.parse_args()
    if a.chains:
        tb = chains(a.scenario, a.chains)
    else:
        from gnuradio.bistatic import replay
        out = tempfile.NamedTemporaryFile(suffix=".csv", delete=False).name
        tb = replay.replay_flowgraph(a.scenario, [("fusion", "scenario", out)])
    wall, per_name = run_polled(tb)
    total = sum(per_name.values())
    for name, cpu in sorted(per_name.items(), key=lambda x: -x[1]):
        if cpu >= 0.005:
            print(f"{name:18s} {cpu:6.2f} s  {100 * cpu / total:4.1f} %")
    print(f"wall {wall:.2f} s, CPU {total:.2f} s")
    if not a.chains:
        os.unlink(out)


if __name__ == "__main__":
    main()
