# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The replay flowgraph: a scenario's recordings in, track CSV(s) out.

The same graph as grc/bistatic_replay.grc (which shows it for two receivers): one
receiver_chain per receiver (SigMF source -> canceller -> CAF detector), every receiver's
detections into a tracker, the tracker into a track sink. Several (method, start) outputs may
share one run: the detections are computed once and fanned out to one tracker each.
"""

import os
import threading
import time

from gnuradio import blocks, gr

from .receiver_chain import receiver_chain, split_overrides


class replay_flowgraph(gr.top_block):
    def __init__(self, scenario, outputs, raster_dir=None):
        """scenario: a loaded scenario (scenario.read_scenario); outputs: list of
        (method, start, csv_path) with start "scenario" or "aoa"."""
        from .tracker import tracker
        from .track_sink import track_sink

        gr.top_block.__init__(self, "bistatic_replay", catch_exceptions=False)
        processing = dict(scenario.processing or {})
        canceller = processing.pop("multicit_canceller", None)
        detector = processing.pop("caf_detector", None)
        tracker_args = processing.pop("tracker", None) or {}
        for key in processing:
            import logging
            logging.getLogger(__name__).warning("processing: ignoring unknown block %r", key)

        self.chains = []
        for rx, recording in zip(scenario.receivers, scenario.recordings):
            chain = receiver_chain(recording, rx["name"], canceller, detector)
            if raster_dir:
                os.makedirs(raster_dir, exist_ok=True)
                sink = blocks.file_sink(gr.sizeof_float * chain.doppler_bins(),
                                        os.path.join(raster_dir, f"{rx['name']}_caf_db.f32"))
            else:
                sink = blocks.null_sink(gr.sizeof_float * chain.doppler_bins())
            self.connect(chain, sink)
            self.chains.append(chain)
        rates = {c.sample_rate_hz for c in self.chains}
        if len(rates) > 1:
            raise ValueError(f"receivers have different sample rates: {sorted(rates)} Hz")
        self.duration_s = max(c.duration_s for c in self.chains)

        hop_s = self.chains[0].hop_s
        self.trackers, self.sinks = [], []
        for method, start, csv_path in outputs:
            initial = scenario.initial_position_m if start == "scenario" else None
            trk = tracker(scenario.receivers, method=method, initial_position_m=initial,
                          hop_s=hop_s, offline=True, **tracker_args)
            snk = track_sink(csv_path, [rx["name"] for rx in scenario.receivers])
            for chain in self.chains:
                self.msg_connect(chain, "detections", trk, "detections")
            self.msg_connect(trk, "track", snk, "track")
            self.trackers.append(trk)
            self.sinks.append(snk)

    def progress_s(self):
        """Seconds of recording processed by the slowest receiver."""
        return min(c.processed_s() for c in self.chains)


def run(scenario_path, outputs, raster_dir=None, progress=None):
    """Runs the replay flowgraph; progress(done_s, total_s) is called twice a second."""
    from .scenario import read_scenario

    scenario = read_scenario(scenario_path)
    tb = replay_flowgraph(scenario, outputs, raster_dir)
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
    return dict(duration_s=tb.duration_s, rows=[s.rows for s in tb.sinks])


def track(scenario_path, out_csv, method="fusion", start="scenario", raster_dir=None, progress=None):
    """The CLI's `track`: one method, one CSV."""
    result = run(scenario_path, [(method, start, out_csv)], raster_dir, progress)
    return dict(duration_s=result["duration_s"], rows=result["rows"][0])
