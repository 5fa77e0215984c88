# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The tracker GR block (the gap filler, Doppler smoother and AoA blocks live beside their
classes in gapfill.py, doppler_kalman.py and aoa.py)."""

import dataclasses
import threading

import pmt
from gnuradio import gr

from .. import detection, grlog
from ..track_sink import drain_stopped_sinks, rows_to_pmt
from .engine import Tracker


class tracker(gr.basic_block):
    """GR block: message ``detections`` in (every receiver's detector connects here), track
    row batches out on ``track`` (track_sink's message schema).

    config: the resolved configuration (config.resolve(), e.g. a GRC variable holding
    ``bistatic.resolve_config(scenario_path)``): its receivers, the detector's hop, the
    scenario's start and its processing.tracker overrides. Or, without a scenario, a receiver
    list (records of config.Receiver or dicts, see links.py): hop and window then those of a
    CAF detector with its defaults (hop_s None), or hop_s given.
    initial_position_m: a known start [x, y] m, "scenario" for the configuration's (with its
    initial_position_sigma_m), or None (start from AoA). Other keyword arguments: engine.Tracker's.

    Offline, the rows come at the end, in batches of batch_rows rows (time order;
    engine.Tracker's keyword, default engine.BATCH_ROWS).
    The track ends with the streams, however they end: an ``eos`` flag from every receiver,
    every upstream block done (a file or device source that simply stops), or ``tb.stop()``.
    Stopped before every receiver ended, the rows of the time already processed are
    published, each flagged ``interrupted``.
    hops / detected_hops: per receiver, the hops received and those with a detection.
    Warnings (unknown receiver, time going backwards, bad message, no track) go to GNU
    Radio's logger under the block's alias, repeated ones rate-limited (grlog.py).
    """

    def __init__(self, config, method="fusion", initial_position_m=None, hop_s=None,
                 offline=True, **kwargs):
        gr.basic_block.__init__(self, name="tracker", in_sig=None, out_sig=None)
        self.log = grlog.BlockLog(self)
        if config is None:
            raise ValueError("tracker: no configuration (was the scenario file found?)")
        if hasattr(config, "receivers"):
            receivers = config.receivers
            if isinstance(initial_position_m, str) and initial_position_m == "scenario":
                initial_position_m = config.initial_position_m
                kwargs.setdefault("initial_position_sigma_m", config.initial_position_sigma_m)
            kwargs = {**config.overrides.get("tracker", {}), **kwargs}
            grid = config.detector
            kwargs.setdefault("notch_hz", config.detector.min_doppler_hz)
            if config.canceller_cit_s is not None:
                kwargs.setdefault("canceller_cit_s", config.canceller_cit_s)
        else:
            from ..config import default_detector_grid
            receivers, grid = config, default_detector_grid()
        hop_s = grid.hop_s if hop_s is None else hop_s
        kwargs.setdefault("window_s", grid.window_s)
        self.engine = Tracker(receivers, method, initial_position_m, hop_s, offline,
                              log=self.log, **kwargs)
        self.num_bad = 0
        self.hops = {n: 0 for n in self.engine.names}
        self.detected_hops = {n: 0 for n in self.engine.names}
        self.interrupted = False
        self._flag = None          # added to every row finish() publishes
        self.engine.on_batch = self._publish_batch   # a long track goes out in batches
        self.stopped = threading.Event()  # set when stop() has published the last rows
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
            self.log.warning("%s", e, key="bad detections message")
            return
        if det.receiver in self.hops and "warmup" not in det.flags and \
                not ("eos" in det.flags and not det.valid):
            self.hops[det.receiver] += 1
            self.detected_hops[det.receiver] += bool(det.valid and det.count)
        self._publish(self.engine.push(det))

    def handle_system(self, msg):
        if pmt.is_pair(msg) and pmt.eqv(pmt.car(msg), pmt.intern("done")):
            self._upstream_done += 1
            if self._upstream_done < len(self.engine.names):
                return
            # the streams ended, with or without an eos tag; the scheduler may hand this
            # "done" over before the detections still queued (the receivers' last hops)
            port = pmt.intern("detections")
            while (queued := self.gateway.delete_head_nowait(port)) is not None:
                self.handle_detections(queued)
            self.finish()
        self.system_handler(msg)

    def start(self):
        self._upstream_done = 0
        self.stopped.clear()
        return True

    def stop(self):
        """Called by the scheduler as this block's thread ends: at the end of the streams
        (then finished already) and on tb.stop() (then the rows so far, flagged)."""
        if not self.engine.finished:
            self.interrupted = True
            self.finish(flag="interrupted")
        self.log.summary()
        self.stopped.set()
        return True

    def _publish(self, rows):
        if rows:
            self.message_port_pub(pmt.intern("track"), rows_to_pmt(rows))

    def _publish_batch(self, rows):
        if self._flag:
            rows = [dataclasses.replace(r, flags=tuple(r.flags) + (self._flag,)) for r in rows]
        self._publish(rows)

    def finish(self, flag=None):
        """End the track now: publish what remains (each row flagged `flag` if given), in
        the engine's batches."""
        self._flag = flag
        self.engine.finish()
        drain_stopped_sinks()  # a sink whose thread ended before this one still writes them
