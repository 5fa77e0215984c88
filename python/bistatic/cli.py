# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The `gr-bistatic` command: simulate, track, evaluate, demo.

Each subcommand runs the module's flowgraphs (the same ones GRC shows) and plain classes; errors
come out as one line on stderr and a non-zero exit, never a traceback (--debug shows it).
"""

import argparse
import logging
import os
import signal
import sys
import threading
import time
import warnings

log = logging.getLogger("gr-bistatic")


def _command_start():
    """time.monotonic() when this command started, so the speed it reports counts start-up and
    imports: passed on by ./gr-bistatic's exec after its build step, else the process start."""
    passed = os.environ.pop("GR_BISTATIC_T0", None)  # not for our child processes
    try:
        if passed:
            return float(passed)
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])  # field 22, starttime
        age_s = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
        return time.monotonic() - max(age_s, 0.0)
    except (OSError, ValueError, IndexError):
        return time.monotonic()


_T_START = _command_start()

from .names import METHODS, PRESETS, STARTS


class CliError(Exception):
    """A user-facing error: printed as one line."""


class Interrupted(Exception):
    """Ctrl-C, after the command kept what it had computed: one line, exit 130."""


_nonfinite = []   # NaN/Inf warnings of the recordings read in this run


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one line each; NaN/Inf in a recording is kept for the exit status."""
    from .sigmf_io import NonFiniteSamplesWarning
    text = str(message).strip().splitlines()[0] if str(message).strip() else category.__name__
    if issubclass(category, NonFiniteSamplesWarning):
        _nonfinite.append(text)
        return
    sys.stderr.write(f"gr-bistatic: warning: {text}\n")


class _LowerLevelFormatter(logging.Formatter):
    """Log records in the warnings' format: `gr-bistatic: warning: ...`."""

    def format(self, record):
        record = logging.makeLogRecord({**record.__dict__, "levelname": record.levelname.lower()})
        return super().format(record)


class Progress:
    """A progress(done_s, total_s) callback drawing a tqdm bar; tqdm stays silent when stderr is
    not a terminal (headless receiver sites, CI). Use as a context manager."""

    def __init__(self, desc):
        self.desc = desc
        self.bar = None

    def __call__(self, done_s, total_s):
        # a Ctrl-C inside tqdm's constructor leaves a half-built bar whose __del__ prints a
        # traceback: SIGINT waits while the bar is built and drawn, and is taken right after
        if threading.current_thread() is not threading.main_thread():
            return self._draw(done_s, total_s)
        held = []
        previous = signal.signal(signal.SIGINT, lambda *sig: held.append(sig))
        try:
            self._draw(done_s, total_s)
        finally:
            signal.signal(signal.SIGINT, previous)
        if held and callable(previous):
            previous(*held[0])
        elif held and previous == signal.SIG_DFL:
            raise KeyboardInterrupt

    def _draw(self, done_s, total_s):
        from tqdm import tqdm
        if self.bar is None:  # initial: the rate counts from here, not from a zero time span
            self.bar = tqdm(total=round(total_s, 1), initial=round(min(done_s, total_s), 1),
                            desc=self.desc, unit="s", leave=False, dynamic_ncols=True,
                            disable=None, mininterval=0.5)
        self.bar.n = round(min(done_s, total_s), 1)
        self.bar.refresh()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()


def cmd_simulate(a):
    from . import simulate
    scene = None
    if a.scene:
        scene = simulate.read_scene(a.scene, preset=a.preset, elements=a.elements,
                                    extra_movers=a.extra_movers)
    try:
        with Progress("simulate") as progress:
            scenario = simulate.simulate(
                preset=a.preset, duration_s=a.duration, elements=a.elements, out_dir=a.out,
                sample_rate_hz=a.sample_rate, seed=a.seed, illuminator=a.illuminator,
                datatype=a.datatype, extra_movers=a.extra_movers, progress=progress, scene=scene)
    except simulate.SimulationInterrupted as e:
        kept = (f"{e.scenario} and truth.csv describe the {e.written_s:.1f} s recorded"
                if e.scenario else f"nothing recorded; {a.out} holds empty recordings")
        raise Interrupted(f"{e}: {kept}") from None
    print(f"wrote {scenario}")
    return 0


def cmd_track(a):
    from . import replay
    out = a.out or "track.csv"
    with Progress("track") as progress:
        result = replay.track(a.scenario, out, method=a.method, start=a.start,
                              raster_dir=a.raster_dir, progress=progress,
                              calibrate=a.calibrate)
    rows = result.rows[0]
    if result.interrupted:
        raise Interrupted(f"interrupted after {result.processed_s:.1f} of {result.duration_s:.1f} "
                          f"s: {out} keeps {rows} rows, flagged 'interrupted'")
    dt = time.monotonic() - _T_START  # start-up and imports included
    print(f"wrote {out}: {rows} rows, {result.duration_s:.1f} s of recording "
          f"in {dt:.1f} s ({result.duration_s / max(dt, 1e-9):.1f}x real time)")
    if result.time_origin_s:
        print(f"time 0 of the track is {result.time_origin_s:.6f} s of the recordings' device time")
    for note in result.calibration_notes():  # the calibrators' log is below the CLI's level
        log.warning("%s", note)
    if rows == 0:
        raise CliError(f"no track: {result.no_track_reason(a.start)}")
    if _nonfinite:  # the track is written; the bad samples still deserve a failing exit
        raise CliError(f"{_nonfinite[0].split(' (')[0]}: the CAF windows holding them were "
                       f"flagged and left out of the track ({out})")
    return 0


def cmd_evaluate(a):
    from . import evaluate, report
    stats = evaluate.evaluate(a.track, a.truth)
    print(f"p50={stats['p50_m']:.3f} m  p90={stats['p90_m']:.3f} m  max={stats['max_m']:.3f} m  "
          f"rows={stats['count']}")
    if a.report:
        path = report.write_report(a.report, [dict(trajectory=os.path.basename(os.path.dirname(
            os.path.abspath(a.track))) or "track", method="track", label=os.path.basename(a.track),
            track_csv=a.track, truth_csv=a.truth)])
        print(f"wrote {path}")
    return 0


def cmd_demo(a):
    from . import demo
    return demo.run(Progress, out_dir=a.out, duration_s=a.duration, elements=a.elements,
                    seed=a.seed)


def _version():
    try:
        from ._version import __version__
    except ImportError:  # a source tree that CMake has not configured
        return "unknown (not built)"
    return __version__


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def build_parser():
    p = argparse.ArgumentParser(prog="gr-bistatic", description=(
        "Passive bistatic drone tracking with LTE illuminators: simulate recordings, track them "
        "with the replay flowgraph, evaluate against truth, or run the whole demo."))
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    p.add_argument("--version", action="version", version=f"gr-bistatic {_version()}")
    # --debug also after the subcommand; SUPPRESS keeps a subcommand from resetting it
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks and debug logs")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    s = sub.add_parser("simulate", parents=[common],
                       help="simulate the paper's scenario into SigMF recordings",
                       description="Simulate an LTE-illuminated drone scene: one SigMF recording "
                       "per receiver, truth.csv and scenario.yml in --out.")
    s.add_argument("--preset", choices=PRESETS, default="u-shape", help="trajectory (default u-shape)")
    s.add_argument("--scene", default=None, metavar="SCENE.yml",
                   help="your own receivers, base stations and waypoints (docs/simulator.md); "
                   "what it leaves out comes from the preset")
    s.add_argument("--duration", type=float, default=None, metavar="S",
                   help="seconds to simulate (default: the whole trajectory)")
    s.add_argument("--elements", type=int, default=4, metavar="M",
                   help="surveillance array elements per receiver (default 4)")
    s.add_argument("--out", default="sim", metavar="DIR", help="output folder (default sim)")
    s.add_argument("--sample-rate", type=float, default=2.5e6, metavar="HZ",
                   help="sample rate (default 2.5e6)")
    s.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    s.add_argument("--illuminator", default="synthetic", metavar="SRC",
                   help="'synthetic' LTE-like downlink or 'capture:PATH' of a real capture")
    s.add_argument("--datatype", choices=("ci16_le", "cf32_le"), default="ci16_le",
                   help="SigMF sample type (default ci16_le)")
    s.add_argument("--extra-movers", action="store_true", help="add a walker and a car")
    s.set_defaults(func=cmd_simulate)

    t = sub.add_parser("track", parents=[common],
                       help="track a drone from a scenario's recordings",
                       description="Run the replay flowgraph (grc/bistatic_replay.grc) on the "
                       "scenario's recordings and write the track CSV.")
    t.add_argument("scenario", metavar="SCENARIO.yml")
    t.add_argument("--out", default=None, metavar="CSV", help="track CSV (default track.csv)")
    t.add_argument("--method", choices=METHODS, default="fusion",
                   help="fusion (default, most accurate), paper, baseline or aoa")
    t.add_argument("--start", choices=STARTS, default="scenario",
                   help="initial position: the scenario's (if given) or from AoA")
    t.add_argument("--raster-dir", default=None, metavar="DIR",
                   help="also save each receiver's time-Doppler raster (float32 dB) there")
    t.add_argument("--calibrate", action=argparse.BooleanOptionalAction, default=True,
                   help="calibrate the arrays from the direct path (the default; "
                        "--no-calibrate: the snapshots as recorded, docs/calibration.md)")
    t.set_defaults(func=cmd_track)

    e = sub.add_parser("evaluate", parents=[common], help="errors of a track against truth",
                       description="Position error of a track CSV against truth.csv: p50, p90, "
                       "max; with --report, a Markdown report with plots.")
    e.add_argument("--track", required=True, metavar="CSV")
    e.add_argument("--truth", required=True, metavar="CSV")
    e.add_argument("--report", default=None, metavar="DIR")
    e.set_defaults(func=cmd_evaluate)

    d = sub.add_parser("demo", parents=[common],
                       help="simulate, track with every method, evaluate, report",
                       description="Simulate the paper's two trajectories, track each with every "
                       "method, evaluate and write the report with the paper's table.")
    d.add_argument("--out", default="demo", metavar="DIR", help="output folder (default demo)")
    d.add_argument("--duration", type=float, default=None, metavar="S",
                   help="seconds per trajectory (default: whole trajectories)")
    d.add_argument("--elements", type=int, default=4, metavar="M")
    d.add_argument("--seed", type=int, default=1)
    d.set_defaults(func=cmd_demo)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    handler = logging.StreamHandler()
    handler.setFormatter(_LowerLevelFormatter("gr-bistatic: %(levelname)s: %(message)s"))
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        handlers=[handler])
    if not args.debug:  # GNU Radio's buffer and scheduler notices are not for the user
        from gnuradio import gr
        gr.logging().set_default_level(gr.log_levels.err)
    warnings.showwarning = _show_warning
    # a receiver site's service manager stops a run with SIGTERM: keep what it computed, as
    # for Ctrl-C
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return args.func(args)
    except Interrupted as e:
        sys.stderr.write(f"gr-bistatic: {e}\n")
        return 130
    except KeyboardInterrupt:
        sys.stderr.write("gr-bistatic: interrupted\n")
        return 130
    except Exception as e:  # one line for the user; --debug for the traceback
        if args.debug:
            raise
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if not isinstance(e, (ValueError, OSError, RuntimeError, CliError)):
            msg = f"{type(e).__name__}: {msg} (internal error; rerun with --debug)"
        sys.stderr.write(f"gr-bistatic: error: {msg}\n")
        return 1


def run(argv=None):
    """main(), then exit without the interpreter's tear-down: releasing GNU Radio's buffers and
    the numpy/scipy modules takes ~0.15 s, 5 % of a 30 s track at 10x real time. Every output
    file is closed by then (the subcommands close what they write)."""
    code = main(argv)
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(int(code or 0))


if __name__ == "__main__":
    run(sys.argv[1:])
