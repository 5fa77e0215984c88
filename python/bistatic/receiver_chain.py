# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""One receiver's chain on a recording: SigMF source -> Multi-CIT canceller -> CAF detector.

A hier block because the number of streams (1 + M) comes from the recording: GRC shows one block
per receiver, the CLI builds the same block, so both run one flowgraph. It takes a scenario YAML
and a receiver name (or index), so that nothing needs reading when GRC compiles the graph.
"""

import logging
import os

from gnuradio import blocks, gr

log = logging.getLogger(__name__)


class receiver_chain(gr.hier_block2):
    """One receiver of a scenario: its recording in, its detections out (message port).

    scenario: path of the scenario YAML; receiver: the receiver's name or index in it.
    raster_dir: if given, the |R(f)| dB raster (float32 vectors of doppler_bins(), one per
    hop) is written to raster_dir/<receiver>_caf_db.f32, for the report's spectrogram.
    calibrate: with an array (2 or more elements), a calibration.direct_path_calibrator
    between the canceller's ``direct_path`` and the detector's detections divides every
    snapshot by the element gains estimated from the direct path (the eNB's direction is
    known from the scenario) and marks each hop ``array_calibrated`` (docs/calibration.md;
    the default: real arrays are never phase-aligned); False passes the detector's snapshots
    unchanged; the scenario's
    processing.direct_path_calibrator overrides DirectPathCalibrator's parameters (e.g.
    min_angle_from_axis_deg). ``calibrator``: that block or None.
    """

    def __init__(self, scenario, receiver=0, raster_dir="", calibrate=True):
        from . import bistatic_python as cpp
        from .config import OVERRIDABLE, block_overrides
        from .scenario import read_scenario
        from .sigmf_io import SigmfRecording, aligned_start_times, sigmf_source

        scn = read_scenario(scenario) if isinstance(scenario, (str, os.PathLike)) else scenario
        names = [rx["name"] for rx in scn.receivers]
        if isinstance(receiver, int):
            if not 0 <= receiver < len(names):
                raise ValueError(f"{scn.path}: no receiver #{receiver} (it has {len(names)})")
            index = receiver
        elif receiver in names:
            index = names.index(receiver)
        else:
            raise ValueError(f"{scn.path}: no receiver named {receiver!r} (it has {names})")
        self.receiver = names[index]
        rx = scn.receivers[index]
        fs, m = scn.sample_rate_hz, rx["num_elements"]
        self.detector = cpp.caf_detector(
            fs, m, receiver=self.receiver,
            **block_overrides(scn, "caf_detector", OVERRIDABLE["caf_detector"], log))
        self.hop_s = self.detector.hop_s()
        # a whole number of hops, so that the detector sees the "eos" tag and ends its
        # messages; ci16 samples stay int16 into the canceller (half the memory and traffic
        # for the 0.5 s it holds: two 4-element chains 15 % less CPU, docs/canceller.md)
        # receivers aligned by core:datetime (rx_time tags) only when every recording has one
        aligned = aligned_start_times([SigmfRecording(p) for p in scn.recordings]) is not None
        self.source = sigmf_source(scn.recordings[index],
                                   length_multiple=int(round(self.hop_s * fs)),
                                   output_type="native", rx_time=aligned)
        self.canceller = cpp.multicit_canceller(
            fs, m, **block_overrides(scn, "multicit_canceller", OVERRIDABLE["multicit_canceller"], log),
            input_type=self.source.output_type)
        vlen = self.detector.doppler_bins()
        if raster_dir:
            os.makedirs(raster_dir, exist_ok=True)
            self.raster_path = os.path.join(raster_dir, f"{self.receiver}_caf_db.f32")
            self.raster = blocks.file_sink(gr.sizeof_float * vlen, self.raster_path)
        else:
            self.raster = blocks.null_sink(gr.sizeof_float * vlen)
        gr.hier_block2.__init__(self, f"receiver_chain_{self.receiver}", gr.io_signature(0, 0, 0),
                                gr.io_signature(0, 0, 0))
        self.message_port_register_hier_out("detections")
        for k in range(m + 1):
            self.connect((self.source, k), (self.canceller, k), (self.detector, k))
        self.connect(self.detector, self.raster)
        self.calibrator = None
        if calibrate and m >= 2 and rx.get("array"):
            from .calibration import direct_path_calibrator
            arr = rx["array"]
            self.calibrator = direct_path_calibrator(
                m, float(arr["spacing_m"]), float(rx["carrier_hz"]), rx["position_m"],
                float(arr.get("axis_deg", 0.0)), rx["illuminator_m"],
                hop_s=self.hop_s, window_s=self.detector.window_s(),
                **block_overrides(scn, "direct_path_calibrator",
                                  OVERRIDABLE["direct_path_calibrator"], log))
            try:  # its log lines name the receiver (an alias is unique per process)
                self.calibrator.set_block_alias(f"calibrator_{self.receiver}")
            except RuntimeError:
                pass
            self.msg_connect(self.canceller, "direct_path", self.calibrator, "direct_path")
            self.msg_connect(self.detector, "detections", self.calibrator, "detections")
            self.msg_connect(self.calibrator, "detections", self, "detections")
        else:
            self.msg_connect(self.detector, "detections", self, "detections")
        self.sample_rate_hz = fs
        self.duration_s = self.source.num_samples / fs

    def doppler_bins(self):
        return self.detector.doppler_bins()

    def processed_s(self):
        """Seconds of the recording the detector has finished."""
        return self.detector.nitems_written(0) * self.hop_s


class receiver_chains(gr.hier_block2):
    """Every receiver of a scenario: one receiver_chain each, all their detections out of one
    message port ``detections`` (connect it to the tracker's). The block GRC's replay graph and
    `gr-bistatic track` both use, so that a scenario of any number of receivers replays.

    scenario: path of the scenario YAML (or a read Scenario); raster_dir, calibrate: as
    receiver_chain's. chains: the receiver_chain blocks (config.resolve(scenario, chains)
    reads their detectors' grid). hop_s: the detectors' hop (s).
    """

    def __init__(self, scenario, raster_dir="", calibrate=True):
        from .scenario import read_scenario

        scn = read_scenario(scenario) if isinstance(scenario, (str, os.PathLike)) else scenario
        gr.hier_block2.__init__(self, "receiver_chains", gr.io_signature(0, 0, 0),
                                gr.io_signature(0, 0, 0))
        self.message_port_register_hier_out("detections")
        self.chains = [receiver_chain(scn, rx["name"], raster_dir or "", calibrate)
                       for rx in scn.receivers]
        for chain, rec in zip(self.chains, scn.recordings):
            window_s = chain.detector.window_s()
            if chain.duration_s < window_s:
                raise ValueError(f"{rec}: {chain.duration_s:.3f} s of recording, shorter than one "
                                 f"CAF window ({window_s:g} s): nothing to track")
        for chain in self.chains:
            self.msg_connect(chain, "detections", self, "detections")
        self.hop_s = self.chains[0].hop_s
        self.duration_s = max(c.duration_s for c in self.chains)

    def processed_s(self):
        """Seconds of recording processed by the slowest receiver."""
        return min(c.processed_s() for c in self.chains)

