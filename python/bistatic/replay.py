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

from gnuradio import gr

from .receiver_chain import receiver_chains
from .scenario import read_scenario
from .tracker import tracker
from .track_sink import track_sink


class replay_flowgraph(gr.top_block):
    def __init__(self, scenario_path, outputs, raster_dir=None):
        """outputs: list of (method, start, csv_path), start "scenario" or "aoa"."""
        gr.top_block.__init__(self, "bistatic_replay", catch_exceptions=False)
        scn = read_scenario(scenario_path)
        self.chains = receiver_chains(scn, raster_dir or "")
        self.duration_s = self.chains.duration_s
        self.trackers, self.sinks = [], []
        for method, start, csv_path in outputs:
            trk = tracker(scenario_path, method, "scenario" if start == "scenario" else None,
                          self.chains.hop_s, True)
            snk = track_sink(csv_path, scenario_path)
            self.msg_connect(self.chains, "detections", trk, "detections")
            self.msg_connect(trk, "track", snk, "track")
            self.trackers.append(trk)
            self.sinks.append(snk)

    def progress_s(self):
        """Seconds of recording processed by the slowest receiver."""
        return self.chains.processed_s()


def run(scenario_path, outputs, raster_dir=None, progress=None):
    """Runs the replay flowgraph; progress(done_s, total_s) is called twice a second."""
    tb = replay_flowgraph(scenario_path, outputs, raster_dir)
    errors = []

    def body():
        try:
            tb.run()
        except Exception as e:  # surfaced in the caller's thread
            errors.append(e)

    worker = threading.Thread(target=body, daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.5)
            if progress:
                progress(tb.progress_s(), tb.duration_s)
    except KeyboardInterrupt:
        tb.stop()  # the sinks keep every row written so far
        tb.wait()
        raise
    if errors:
        raise errors[0]
    for snk in tb.sinks:
        snk.close()
    return dict(duration_s=tb.duration_s, rows=[s.rows for s in tb.sinks])


def track(scenario_path, out_csv, method="fusion", start="scenario", raster_dir=None, progress=None):
    """The CLI's `track`: one method, one CSV."""
    result = run(scenario_path, [(method, start, out_csv)], raster_dir, progress)
    return dict(duration_s=result["duration_s"], rows=result["rows"][0])
