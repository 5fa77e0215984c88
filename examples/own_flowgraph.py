#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Two receivers in your own flowgraph: recordings -> canceller -> CAF detector -> tracker -> CSV.

Standard GNU Radio blocks carry the samples (a file source per receiver, a deinterleave into the
reference and the surveillance elements); for a live node put a UHD source where the file source
is. The sites' geometry and the drone's start come from a scenario YAML (what
`gr-bistatic simulate --datatype cf32_le` writes); the samples are read as plain cf32 files.

    gr-bistatic simulate --preset triangle --duration 4 --elements 2 --datatype cf32_le --out sim
    python3 own_flowgraph.py sim/scenario.yml track.csv
    gr-bistatic evaluate --track track.csv --truth sim/truth.csv

See docs/flowgraphs.md.
"""

import sys

from gnuradio import blocks, gr
from gnuradio import bistatic


class own_flowgraph(gr.top_block):
    def __init__(self, scenario_path, out_csv):
        gr.top_block.__init__(self, "own_flowgraph")
        scn = bistatic.read_scenario(scenario_path)       # sites, recordings, start, rate
        config = bistatic.resolve_config(scn)             # and the detector's hop and window
        fs = scn.sample_rate_hz
        self.tracker = bistatic.tracker(config, "fusion", "scenario", offline=True)
        self.sink = bistatic.track_sink(out_csv, config)
        self.msg_connect(self.tracker, "track", self.sink, "track")
        for rx, meta in zip(scn.receivers, scn.recordings):
            m = rx["num_elements"]                        # surveillance elements
            data = meta.replace(".sigmf-meta", ".sigmf-data")
            src = blocks.file_source(gr.sizeof_gr_complex, data, False)
            split = blocks.deinterleave(gr.sizeof_gr_complex)   # frame: ref, surv_1..surv_M
            canceller = bistatic.multicit_canceller(fs, m)
            detector = bistatic.caf_detector(fs, m, hop_s=config.detector.hop_s,
                                             receiver=rx["name"])
            self.connect(src, split)
            for k in range(m + 1):
                self.connect((split, k), (canceller, k), (detector, k))
            # |R(f)| in dB, one vector per hop: a QT time raster or a file sink would go here
            self.connect(detector, blocks.null_sink(gr.sizeof_float * detector.doppler_bins()))
            self.msg_connect(detector, "detections", self.tracker, "detections")


def main(argv):
    if len(argv) != 3:
        print(f"usage: {argv[0]} SCENARIO.yml OUT.csv", file=sys.stderr)
        return 2
    tb = own_flowgraph(argv[1], argv[2])
    tb.run()
    print(f"wrote {argv[2]}: {tb.sink.rows} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
