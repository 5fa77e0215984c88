# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Qt GUI of the tracker: Doppler versus time and the trajectory, live.

Panel 1: per receiver, every detected Doppler (dots), the baseline (the
highest CAF peak of each hop, thin line) and the proposed Doppler (the one
the tracker used, doppler_<rx>_hz of its rows, thick line). Panel 2: the
trajectory x/y of the track rows, the receivers and their illuminators, and
optionally the truth of a simulator preset.

Threading: GNU Radio calls the message handlers from its scheduler threads;
they only decode and append to TrackPlotData under its lock. A QTimer in the
GUI thread copies the buffers and redraws (update_hz). PyQt5 and matplotlib
are imported only when the widget is made, so ``from gnuradio import bistatic``
does not need Qt.
"""

import bisect
import logging
import math
import threading

import numpy as np
import pmt
from gnuradio import gr

from . import detection
from .names import PRESETS
from .track_sink import rows_from_pmt

log = logging.getLogger(__name__)

TRUTH_PRESETS = ("",) + PRESETS
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


class TrackPlotData:
    """Thread-safe buffers of what the plot shows (usable without Qt).

    receivers: receiver names, or the tracker's receiver dicts (their positions
    are then drawn), or a scenario YAML path (its receivers), or None
    (receivers appear as their messages arrive). history_s: the Doppler panel keeps the last history_s
    seconds; the trajectory keeps at most max_track_rows rows.
    """

    def __init__(self, receivers=None, history_s=60.0, max_track_rows=200000):
        if not (history_s > 0 and math.isfinite(history_s)):
            raise ValueError(f"history_s must be positive and finite, got {history_s}")
        self.history_s = float(history_s)
        self.max_track_rows = int(max_track_rows)
        self.sites = {}
        self.names = []
        if isinstance(receivers, str):
            from .scenario import read_scenario
            receivers = read_scenario(receivers, open_recordings=False).receivers
        for r in receivers or ():
            if isinstance(r, dict):
                name = str(r["name"])
                self.sites[name] = (tuple(float(v) for v in r["position_m"]),
                                    tuple(float(v) for v in r["illuminator_m"]))
            else:
                name = str(r)
            if name not in self.names:
                self.names.append(name)
        self._lock = threading.Lock()
        self._det = {n: self._empty_det() for n in self.names}
        self._rows_t, self._rows_x, self._rows_y, self._rows_f = [], [], [], []
        self.detections_received = 0
        self.rows_received = 0
        self.num_bad = 0
        self.version = 0            # bumped on every change: the GUI skips idle redraws

    @staticmethod
    def _empty_det():
        return {"t": [], "f": [], "bt": [], "bf": []}

    # ---- producers (any thread) ---------------------------------------------------------
    def add_detections(self, det):
        """One detection.Detections (invalid hops and the eos marker are counted, not drawn)."""
        with self._lock:
            self.detections_received += 1
            if not det.valid or "eos" in det.flags or not math.isfinite(det.time_s):
                return
            d = self._det.get(det.receiver)
            if d is None:
                self.names.append(det.receiver)
                d = self._det[det.receiver] = self._empty_det()
            f = np.asarray(det.doppler_hz, float)
            f = f[np.isfinite(f)]
            d["t"].extend([det.time_s] * len(f))
            d["f"].extend(f.tolist())
            if math.isfinite(det.baseline_doppler_hz):
                d["bt"].append(det.time_s)
                d["bf"].append(det.baseline_doppler_hz)
            self._prune(d, det.time_s - self.history_s)
            self.version += 1

    def add_rows(self, rows):
        """TrackRows in time order. A batch that starts at or before rows already held
        replaces them from there (an offline tracker republishing its smoothed track)."""
        rows = [r for r in rows if math.isfinite(r.time_s) and math.isfinite(r.x_m)
                and math.isfinite(r.y_m)]
        if not rows:
            return
        with self._lock:
            self.rows_received += len(rows)
            k = bisect.bisect_left(self._rows_t, rows[0].time_s)
            del self._rows_t[k:], self._rows_x[k:], self._rows_y[k:], self._rows_f[k:]
            for r in rows:
                self._rows_t.append(r.time_s)
                self._rows_x.append(r.x_m)
                self._rows_y.append(r.y_m)
                self._rows_f.append(dict(r.doppler_hz))
                for n in r.doppler_hz:
                    if n not in self._det:
                        self.names.append(n)
                        self._det[n] = self._empty_det()
            extra = len(self._rows_t) - self.max_track_rows
            if extra > 0:
                del self._rows_t[:extra], self._rows_x[:extra], self._rows_y[:extra]
                del self._rows_f[:extra]
            self.version += 1

    @staticmethod
    def _prune(d, t_min):
        k = bisect.bisect_left(d["t"], t_min)
        if k > 1000:   # amortized: cut in chunks
            del d["t"][:k], d["f"][:k]
        k = bisect.bisect_left(d["bt"], t_min)
        if k > 1000:
            del d["bt"][:k], d["bf"][:k]

    # ---- consumer (GUI thread) ----------------------------------------------------------
    def snapshot(self):
        """Copies of the buffers as numpy arrays: {"version", "names", "detections":
        {name: (t, f, baseline_t, baseline_f)}, "track_t", "track_xy", "proposed":
        {name: (t, f)} (the proposed Doppler of the last history_s seconds of rows)}."""
        with self._lock:
            names = list(self.names)
            dets = {n: tuple(np.asarray(self._det[n][k], float) for k in ("t", "f", "bt", "bf"))
                    for n in names}
            t = np.asarray(self._rows_t, float)
            xy = np.column_stack([np.asarray(self._rows_x, float),
                                  np.asarray(self._rows_y, float)])
            k = bisect.bisect_left(self._rows_t, t[-1] - self.history_s) if len(t) else 0
            recent = self._rows_f[k:]
            prop = {n: (t[k:], np.array([r.get(n, math.nan) for r in recent], float))
                    for n in names}
            return {"version": self.version, "names": names, "detections": dets,
                    "track_t": t, "track_xy": xy, "proposed": prop}


def truth_path(preset, step_s=0.05):
    """(t, xy, trajectory) of a simulator preset over its duration; None for ''.
    Past its duration the simulator flies the path back: trajectory.position(t) knows."""
    if not preset:
        return None
    from . import scene
    traj = scene.preset_trajectory(preset)
    dur = traj.duration_s if math.isfinite(traj.duration_s) else 120.0
    t = np.arange(0.0, dur + step_s / 2, step_s)
    return t, np.asarray(traj.position(t), float).reshape(-1, 2), traj


def _make_widget(data, truth, update_hz, title):
    """The QWidget (matplotlib FigureCanvas) and its redraw QTimer; GUI thread only."""
    from PyQt5 import QtCore, QtWidgets
    from matplotlib.backends.backend_qt5agg import FigureCanvasQTAgg as FigureCanvas
    from matplotlib.figure import Figure

    class TrackPlotWidget(QtWidgets.QWidget):
        def __init__(self):
            super().__init__()
            self.data = data
            self.truth = truth
            self.redraws = 0
            self._version = -1
            self.fig = Figure(figsize=(10, 4), dpi=90, tight_layout=True)
            self.canvas = FigureCanvas(self.fig)
            self.canvas.setSizePolicy(QtWidgets.QSizePolicy.Expanding,
                                      QtWidgets.QSizePolicy.Expanding)
            self.canvas.setMinimumSize(480, 260)
            layout = QtWidgets.QVBoxLayout(self)
            layout.setContentsMargins(0, 0, 0, 0)
            layout.addWidget(self.canvas)
            self.ax_f = self.fig.add_subplot(1, 2, 1)
            self.ax_xy = self.fig.add_subplot(1, 2, 2)
            if title:
                self.fig.suptitle(title, fontsize=9)
            self.ax_f.set_xlabel("time (s)")
            self.ax_f.set_ylabel("bistatic Doppler (Hz)")
            self.ax_f.set_title("Doppler: detected, baseline, proposed", fontsize=9)
            self.ax_f.grid(True, alpha=0.3)
            self.ax_xy.set_xlabel("x (m)")
            self.ax_xy.set_ylabel("y (m)")
            self.ax_xy.set_title("trajectory", fontsize=9)
            self.ax_xy.set_aspect("equal", adjustable="datalim")
            self.ax_xy.grid(True, alpha=0.3)
            self._lines = {}
            if truth is not None:
                self.ax_xy.plot(truth[1][:, 0], truth[1][:, 1], "--", color="0.5", lw=1,
                                label="truth")
                self.truth_dot, = self.ax_xy.plot([], [], "o", color="0.5", ms=5)
            self.track_line, = self.ax_xy.plot([], [], "-", color="tab:red", lw=1.5,
                                               label="track")
            self.track_dot, = self.ax_xy.plot([], [], "o", color="tab:red", ms=6)
            for k, (name, (rx, tx)) in enumerate(data.sites.items()):
                c = _COLORS[k % len(_COLORS)]
                self.ax_xy.plot([rx[0]], [rx[1]], "^", color=c, ms=8, label=name)
            self.ax_xy.legend(loc="upper right", fontsize=7)
            self.timer = QtCore.QTimer(self)
            self.timer.timeout.connect(self.redraw)
            self.timer.start(int(round(1000.0 / update_hz)))

        def _receiver_lines(self, name):
            if name not in self._lines:
                c = _COLORS[len(self._lines) % len(_COLORS)]
                ax = self.ax_f
                self._lines[name] = (
                    ax.plot([], [], ".", color=c, ms=2, alpha=0.35, label=f"{name} detected")[0],
                    ax.plot([], [], "-", color=c, lw=0.7, alpha=0.6, label=f"{name} baseline")[0],
                    ax.plot([], [], "-", color=c, lw=2.0, label=f"{name} proposed")[0])
                ax.legend(loc="upper right", fontsize=7, ncol=max(1, len(self._lines)))
            return self._lines[name]

        def redraw(self):
            snap = self.data.snapshot()
            if snap["version"] == self._version:
                return
            self._version = snap["version"]
            t_end = -math.inf
            for name in snap["names"]:
                t, f, bt, bf = snap["detections"][name]
                pt, pf = snap["proposed"][name]
                det_l, base_l, prop_l = self._receiver_lines(name)
                det_l.set_data(t, f)
                base_l.set_data(bt, bf)
                ok = np.isfinite(pf)
                prop_l.set_data(pt[ok], pf[ok])
                for arr in (t, bt, pt):
                    if len(arr):
                        t_end = max(t_end, float(arr[-1]))
            if math.isfinite(t_end):
                self.ax_f.set_xlim(max(0.0, t_end - self.data.history_s), t_end + 0.5)
            self.ax_f.relim()
            self.ax_f.autoscale_view(scalex=False, scaley=True)
            xy, tt = snap["track_xy"], snap["track_t"]
            self.track_line.set_data(xy[:, 0], xy[:, 1])
            if len(xy):
                self.track_dot.set_data(xy[-1:, 0], xy[-1:, 1])
                if self.truth is not None:
                    p = np.asarray(self.truth[2].position(float(tt[-1])), float).ravel()
                    self.truth_dot.set_data(p[:1], p[1:2])
            self.ax_xy.relim()
            self.ax_xy.autoscale_view()
            self.canvas.draw_idle()
            self.redraws += 1

    return TrackPlotWidget()


class track_plot(gr.basic_block):
    """GR Qt GUI block (message only): "detections" in (connect every receiver's CAF
    detector), "track" in (the tracker's rows). qwidget() gives the QWidget to put
    in the window (made on first call, in the GUI thread; needs a QApplication).

    receivers: names, receiver dicts or a scenario YAML (None: from the messages); truth: "" or a
    simulator preset ("u-shape", "triangle") whose trajectory is overlaid;
    update_hz: redraw rate; history_s: span of the Doppler panel; title: figure title.
    """

    def __init__(self, receivers=None, truth="", update_hz=4.0, history_s=60.0, title=""):
        gr.basic_block.__init__(self, name="track_plot", in_sig=None, out_sig=None)
        if truth not in TRUTH_PRESETS:
            raise ValueError(f"truth must be one of {TRUTH_PRESETS}, got {truth!r}")
        if not (update_hz > 0 and update_hz <= 50):
            raise ValueError(f"update_hz must be in (0, 50], got {update_hz}")
        self.data = TrackPlotData(receivers, history_s)
        self.truth = truth_path(truth)
        self.update_hz = float(update_hz)
        self.title = str(title)
        self._widget = None
        self.message_port_register_in(pmt.intern("detections"))
        self.message_port_register_in(pmt.intern("track"))
        self.set_msg_handler(pmt.intern("detections"), self.handle_detections)
        self.set_msg_handler(pmt.intern("track"), self.handle_track)

    # counters (tests, status)
    @property
    def detections_received(self):
        return self.data.detections_received

    @property
    def rows_received(self):
        return self.data.rows_received

    @property
    def redraws(self):
        return self._widget.redraws if self._widget is not None else 0

    def handle_detections(self, msg):
        try:
            self.data.add_detections(detection.from_pmt(msg))
        except ValueError as e:
            self.data.num_bad += 1
            log.warning("track_plot: %s", e)

    def handle_track(self, msg):
        try:
            self.data.add_rows(rows_from_pmt(msg))
        except ValueError as e:
            self.data.num_bad += 1
            log.warning("track_plot: %s", e)

    def qwidget(self):
        if self._widget is None:
            self._widget = _make_widget(self.data, self.truth, self.update_hz, self.title)
        return self._widget

    def stop(self):
        log.info("track_plot: %d detections, %d track rows received",
                 self.detections_received, self.rows_received)
        return True
