# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The tracker GR block (the gap filler, Doppler smoother and AoA blocks live beside their
classes in gapfill.py, doppler_kalman.py and aoa.py)."""

import logging

import pmt
from gnuradio import gr

from .. import detection
from ..track_sink import rows_to_pmt
from .engine import Tracker

log = logging.getLogger(__name__)


class tracker(gr.basic_block):
    """GR block: message ``detections`` in (every receiver's detector connects here), track
    row batches out on ``track`` (track_sink's message schema).

    config: the resolved configuration (config.resolve(), e.g. a GRC variable holding
    ``bistatic.resolve_config(scenario_path)``): its receivers, the detector's hop, the
    scenario's start and its processing.tracker overrides. Or, without a scenario, a receiver
    list (records of config.Receiver or dicts, see links.py) with hop_s given.
    initial_position_m: a known start [x, y] m, "scenario" for the configuration's (with its
    initial_position_sigma_m), or None (start from AoA). Other keyword arguments: engine.Tracker's.
    """

    def __init__(self, config, method="fusion", initial_position_m=None, hop_s=None,
                 offline=True, **kwargs):
        gr.basic_block.__init__(self, name="tracker", in_sig=None, out_sig=None)
        if config is None:
            raise ValueError("tracker: no configuration (was the scenario file found?)")
        if hasattr(config, "receivers"):
            receivers = config.receivers
            if isinstance(initial_position_m, str) and initial_position_m == "scenario":
                initial_position_m = config.initial_position_m
                kwargs.setdefault("initial_position_sigma_m", config.initial_position_sigma_m)
            kwargs = {**config.overrides.get("tracker", {}), **kwargs}
            hop_s = config.detector.hop_s if hop_s is None else hop_s
            kwargs.setdefault("notch_hz", config.detector.min_doppler_hz)
        else:
            receivers = config
            hop_s = 0.05 if hop_s is None else hop_s
        self.engine = Tracker(receivers, method, initial_position_m, hop_s, offline, **kwargs)
        self.num_bad = 0
        self.message_port_register_in(pmt.intern("detections"))
        self.message_port_register_out(pmt.intern("track"))
        self.set_msg_handler(pmt.intern("detections"), self.handle_detections)
        # GNU Radio marks a message-only block finished at the FIRST upstream "done": with one
        # detector per receiver that would drop the slower receivers' last hops. Finish only
        # once every receiver's detector is done.
        self._upstream_done = 0
        self.set_msg_handler(pmt.intern("system"), self.handle_system)

    @property
    def num_unknown(self):
        return sum(self.engine.unknown.values())

    def handle_detections(self, msg):
        try:
            det = detection.from_pmt(msg)
        except ValueError as e:
            self.num_bad += 1
            log.warning("tracker: %s", e)
            return
        self._publish(self.engine.push(det))

    def handle_system(self, msg):
        if pmt.is_pair(msg) and pmt.eqv(pmt.car(msg), pmt.intern("done")):
            self._upstream_done += 1
            if self._upstream_done < len(self.engine.names):
                return
        self.system_handler(msg)

    def _publish(self, rows):
        if rows:
            self.message_port_pub(pmt.intern("track"), rows_to_pmt(rows))

    def finish(self):
        """Force the end (e.g. a flowgraph stopped without eos): publish what remains."""
        self._publish(self.engine.finish())
