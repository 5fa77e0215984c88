# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""One receiver's chain on a recording: SigMF source -> Multi-CIT canceller -> CAF detector.

A hier block because the number of streams (1 + M) comes from the recording: GRC shows one block
per receiver, the CLI builds the same block, so both run one flowgraph.
"""

import logging

from gnuradio import blocks, gr

log = logging.getLogger(__name__)


def split_overrides(block_name, overrides, allowed):
    """Checks the processing overrides for one block: unknown keys are warned about and dropped."""
    overrides = dict(overrides or {})
    for key in sorted(set(overrides) - set(allowed)):
        log.warning("processing.%s: ignoring unknown parameter %r", block_name, key)
        overrides.pop(key)
    return overrides


CANCELLER_PARAMETERS = ("taps", "cit_s", "doppler_taps", "regularization", "estimation_decimation")
DETECTOR_PARAMETERS = ("window_s", "hop_s", "max_doppler_hz", "delay_bins", "gamma", "cfar_cells",
                       "guard_cells", "min_doppler_hz")


class receiver_chain(gr.hier_block2):
    """Recording of one receiver in, its detections (message port) and |R(f)| dB raster out.

    Output 0: float vectors of doppler_bins() (one per hop), the time-Doppler raster.
    Message output "detections": the CAF detector's per-hop dict (see detection.py).
    """

    def __init__(self, recording, receiver="rx1", canceller=None, detector=None):
        from . import bistatic_python as cpp
        from .sigmf_io import sigmf_source

        self.source = sigmf_source(recording)
        fs = self.source.sample_rate_hz
        m = self.source.recording.num_channels - 1
        if m < 1:
            raise ValueError(f"{recording}: needs a reference and at least one surveillance channel")
        canceller = split_overrides("multicit_canceller", canceller, CANCELLER_PARAMETERS)
        detector = split_overrides("caf_detector", detector, DETECTOR_PARAMETERS)
        self.canceller = cpp.multicit_canceller(fs, m, **canceller)
        self.detector = cpp.caf_detector(fs, m, receiver=receiver, **detector)
        vlen = self.detector.doppler_bins()
        gr.hier_block2.__init__(self, f"receiver_chain_{receiver}", gr.io_signature(0, 0, 0),
                                gr.io_signature(1, 1, gr.sizeof_float * vlen))
        self.message_port_register_hier_out("detections")
        for k in range(m + 1):
            self.connect((self.source, k), (self.canceller, k), (self.detector, k))
        self.connect((self.detector, 0), self)
        self.msg_connect(self.detector, "detections", self, "detections")
        self.receiver = receiver
        self.hop_s = detector.get("hop_s", 0.05)
        self.num_surveillance = m
        self.sample_rate_hz = fs
        self.duration_s = self.source.recording.num_samples / fs

    def doppler_bins(self):
        return self.detector.doppler_bins()

    def processed_s(self):
        """Seconds of the recording the detector has finished."""
        return self.detector.nitems_written(0) * self.hop_s
