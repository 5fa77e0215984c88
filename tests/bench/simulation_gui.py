#!/usr/bin/python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Does grc/bistatic_simulation_gui.grc hold real time? Compiles it with grcc, runs the
generated Python offscreen (QT_QPA_PLATFORM=offscreen, its window shown) for --wall-s seconds
and prints, as the last line,

    simulation_gui sim_s=... wall_s=... realtime_ratio=... lag_s=... cpu_per_sim_s=...

sim_s: signal time both detectors have put out (hops * hop_s + window_s); lag_s: wall time
since start minus sim_s at the end (the throttle paces the sources at real time, so a graph
that keeps up stays about one CAF window plus the canceller's latency behind, ~1 s, whatever
the run's length; one that does not keeps falling behind); steady_ratio: simulated seconds
per wall second after --warmup-s (1.0 = holds real time); cpu_per_sim_s: the process's CPU
seconds per simulated second after the warm-up (2 cores give at most 2.0). Also that CPU per
thread (GNU Radio names a block's thread after the block; "python3" is Qt's main thread) and
the start-up CPU.

    /usr/bin/python3 tests/bench/simulation_gui.py [--wall-s 30] [--grc G.grc] [-- GRAPH ARGS]

A benchmark, not a test: on this shared 2-core machine the other sessions' load decides the
ratio (at load 13 the process gets half a core), so a timed assertion would fail for reasons
outside the module. Run it from the source tree with PYTHONPATH at a build's test_modules, or
against the installed module.
"""

import argparse
import glob
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GRC = os.path.join(SOURCE, "grc", "bistatic_simulation_gui.grc")


def thread_cpu():
    """{thread name: CPU seconds} of this process's live threads, summed per name."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for task in glob.glob("/proc/self/task/*"):
        try:
            with open(os.path.join(task, "comm")) as f:
                name = f.read().strip()
            with open(os.path.join(task, "stat")) as f:
                st = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + (int(st[11]) + int(st[12])) / tick
    return out


def compile_graph(out_dir, grc):
    env = dict(os.environ)
    env.setdefault("GRC_BLOCKS_PATH", os.path.join(SOURCE, "grc"))
    from gnuradio import gr
    paths = gr.prefs().get_string("grc", "global_blocks_path", "").split(os.pathsep)
    # an installed copy of our yml would win over the source's (see tests/test_flowgraphs.py)
    env.setdefault("GR_CONF_GRC_GLOBAL_BLOCKS_PATH", os.pathsep.join(
        p for p in paths if p and not glob.glob(os.path.join(p, "bistatic_*.block.yml"))))
    grcc = shutil.which("grcc") or "/usr/bin/grcc"
    subprocess.run([grcc, "-o", out_dir, grc], check=True, env=env, capture_output=True)
    return os.path.join(out_dir, "bistatic_simulation_gui.py")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wall-s", type=float, default=30.0)
    ap.add_argument("--warmup-s", type=float, default=8.0,
                    help="the steady-state figures count from here")
    ap.add_argument("--grc", default=GRC, help="another version of the graph, for an A/B run")
    ap.add_argument("graph_args", nargs="*", help="the graph's own options, after --")
    args = ap.parse_args()
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    tmp = tempfile.mkdtemp(prefix="bistatic_gui_bench_")
    os.environ.setdefault("XDG_RUNTIME_DIR", tmp)
    os.environ["XDG_CONFIG_HOME"] = os.path.join(tmp, "config")   # QSettings stay out of $HOME
    try:
        path = compile_graph(tmp, args.grc)
        spec = importlib.util.spec_from_file_location("bistatic_simulation_gui", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        from PyQt5 import Qt
        app = Qt.QApplication(sys.argv[:1])
        options = mod.argument_parser().parse_args(args.graph_args)
        tb = mod.bistatic_simulation_gui(**vars(options))
        cpu_start = time.process_time()
        tb.start()
        tb.show()
        t0 = time.monotonic()
        result = {}

        def sim_s():
            hops = min(tb.detector_0.nitems_written(0), tb.detector_1.nitems_written(0))
            return hops * tb.hop_s + tb.window_s if hops else 0.0

        def poll():
            el = time.monotonic() - t0
            if "warm" not in result and el >= args.warmup_s:
                result["warm"] = (el, sim_s(), time.process_time(), thread_cpu())
            if el >= args.wall_s:
                result.update(wall_s=el, sim_s=sim_s(), cpu_s=time.process_time() - cpu_start,
                              threads=thread_cpu(), cpu_end=time.process_time())
                tb.stop()
                tb.wait()
                app.quit()

        timer = Qt.QTimer()
        timer.timeout.connect(poll)
        timer.start(100)
        app.exec_()
        w_el, w_sim, w_cpu, w_threads = result["warm"]
        sim, wall = result["sim_s"], result["wall_s"]
        steady_sim = max(sim - w_sim, 1e-9)
        threads = sorted(((k, v - w_threads.get(k, 0.0)) for k, v in result["threads"].items()),
                         key=lambda kv: -kv[1])
        print(f"after the first {w_el:.0f} s, CPU s per simulated s per thread:",
              json.dumps({k: round(v / steady_sim, 3) for k, v in threads if v >= 0.05}))
        print(f"start-up CPU s: {cpu_start:.2f}; load average: {os.getloadavg()[0]:.1f}")
        # steady state: simulated seconds per wall second and CPU after the warm-up (start-up
        # work of Qt and matplotlib, the canceller's first windows)
        print(f"simulation_gui sim_s={sim:.2f} wall_s={wall:.2f} realtime_ratio={sim / wall:.3f} "
              f"lag_s={wall - sim:.2f} steady_ratio={steady_sim / (wall - w_el):.3f} "
              f"cpu_per_sim_s={(result['cpu_end'] - w_cpu) / steady_sim:.2f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
