# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The replay flowgraph: a scenario's recordings in, track CSV(s) out.

The graph of grc/bistatic_replay.grc, built here from the same blocks with the same parameters:
receiver_chains (one SigMF source -> canceller -> CAF detector per receiver of the scenario),
their detections into a tracker, the tracker into a track sink.
Several (method, start) outputs may share one run: the detections are computed once and fanned
out to one tracker each (the demo uses that).
"""

import threading
from dataclasses import dataclass

from gnuradio import gr

from .config import resolve
from .receiver_chain import receiver_chains
from .scenario import read_scenario
from .track_sink import track_sink
from .tracking.blocks import tracker


class replay_flowgraph(gr.top_block):
    def __init__(self, scenario_path, outputs, raster_dir=None, calibrate=True,
                 detection_sinks=()):
        """outputs: list of (method, start, csv_path), start "scenario" or "aoa"; calibrate:
        the arrays' calibration from the direct path (receiver_chain's); detection_sinks:
        more blocks given every receiver's detections (their ``detections`` port), as the
        trackers are (the campaign records them)."""
        gr.top_block.__init__(self, "bistatic_replay", catch_exceptions=False)
        scn = read_scenario(scenario_path)
        self.chains = receiver_chains(scn, raster_dir or "", calibrate)
        # what the tracker, sink and report need, with the detectors' actual grid
        self.config = resolve(scn, self.chains.chains)
        self.duration_s = self.chains.duration_s
        self.trackers, self.sinks = [], []
        for method, start, csv_path in outputs:
            trk = tracker(self.config, method, "scenario" if start == "scenario" else None,
                          offline=True)
            snk = track_sink(csv_path, self.config)
            self.msg_connect(self.chains, "detections", trk, "detections")
            self.msg_connect(trk, "track", snk, "track")
            self.trackers.append(trk)
            self.sinks.append(snk)
        for blk in detection_sinks:
            self.msg_connect(self.chains, "detections", blk, "detections")

    def progress_s(self):
        """Seconds of recording processed by the slowest receiver."""
        return self.chains.processed_s()


@dataclass
class ReplayResult:
    """What a replay computed: rows per output (in the order of `outputs`), and per receiver
    the hops its detector produced and how many held a detection."""
    duration_s: float
    processed_s: float
    rows: list
    interrupted: bool
    hops: dict
    detected_hops: dict
    recordings: dict          # receiver name -> recording path
    time_origin_s: float      # absolute time (rx_time / core:datetime) of track time 0; 0 if none
    config: object            # the run's config.ResolvedConfig (the report's receivers, grid)
    # receiver name -> (calibrated hops, uncalibrated hops, calibration.ArrayCalibration at
    # the end) of each receiver with a direct-path calibrator
    calibration: dict = None

    def calibration_notes(self):
        """One line per receiver whose array was not calibrated for more than a tenth of its
        hops (endfire, a weak direct path, misfit)."""
        notes = []
        for name, (good, bad, cal) in (self.calibration or {}).items():
            if bad <= 0.1 * (good + bad):
                continue
            why = cal.reason or "not valid for a while"
            if why == "endfire":
                why += f", eNB {cal.enb_angle_from_axis_deg:.1f} deg from the axis"
            notes.append(f"{name}: array not calibrated ({why}) for {bad} of {good + bad} hops: "
                         f"its bearings were down-weighted")
        return notes

    def no_track_reason(self, start="scenario"):
        """One line saying why a track has no rows: the receiver that saw nothing and the
        likely cause, else the start."""
        for name, n in self.hops.items():
            if n == 0:
                return f"{name} ({self.recordings[name]}): no complete CAF window in the recording"
        for name, n in self.hops.items():
            if self.detected_hops[name] == 0:
                return (f"{name} ({self.recordings[name]}): no detection in {n} hops; check gain, "
                        f"cable, channel count")
        if start == "aoa":
            return ("the start could not be found from AoA; give target.initial_position_m in "
                    "the scenario and use --start scenario")
        return "no track rows (the receivers' detections never overlap in time)"


def run(scenario_path, outputs, raster_dir=None, progress=None, calibrate=True,
        detection_sinks=()):
    """Runs the replay flowgraph (calibrate, detection_sinks: replay_flowgraph's);
    progress(done_s, total_s) is called twice a second.
    Ctrl-C stops the flowgraph: the result then holds the rows computed so far (flagged
    `interrupted`) and says interrupted."""
    tb = replay_flowgraph(scenario_path, outputs, raster_dir, calibrate, detection_sinks)
    errors = []

    def body():
        try:
            tb.run()
        except Exception as e:  # surfaced in the caller's thread
            errors.append(e)

    worker = threading.Thread(target=body, daemon=True)
    interrupted = False
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.5)
            if progress:
                progress(tb.progress_s(), tb.duration_s)
    except KeyboardInterrupt:
        interrupted = True
        tb.stop()  # each tracker publishes the rows of the time processed, flagged
        worker.join()
    if errors:
        raise errors[0]
    for trk in tb.trackers:  # the scheduler may still be in a tracker's stop() (after tb.stop())
        trk.stopped.wait(60)
    for snk in tb.sinks:
        snk.close()  # handles the rows still queued, then closes the CSV
    for chain in tb.chains.chains:  # NaN/Inf counted by the sources as they read
        chain.source.warn_nonfinite()
    counts = tb.trackers[0]
    return ReplayResult(duration_s=tb.duration_s, processed_s=tb.progress_s(),
                        rows=[s.rows for s in tb.sinks],
                        interrupted=interrupted and any(t.interrupted for t in tb.trackers),
                        hops=dict(counts.hops), detected_hops=dict(counts.detected_hops),
                        recordings={r.name: r.recording for r in tb.config.receivers},
                        time_origin_s=counts.engine.time_origin_s or 0.0,
                        config=tb.config,
                        calibration={c.receiver: (c.calibrator.calibrated_hops,
                                                  c.calibrator.uncalibrated_hops,
                                                  c.calibrator.calibrator.calibration)
                                     for c in tb.chains.chains
                                     if c.calibrator is not None and c.calibrator.calibrator})


def track(scenario_path, out_csv, method="fusion", start="scenario", raster_dir=None, progress=None,
          calibrate=True):
    """The CLI's `track`: one method, one CSV."""
    return run(scenario_path, [(method, start, out_csv)], raster_dir, progress, calibrate)
