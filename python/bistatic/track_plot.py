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
GUI thread copies the buffers and redraws (update_hz), blitting the data lines on a
background of the axes (see _make_widget). PyQt5 and matplotlib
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
    def snapshot(self, max_track_points=None):
        """Copies of the buffers as numpy arrays: {"version", "names", "detections":
        {name: (t, f, baseline_t, baseline_f)}, "track_t", "track_xy", "proposed":
        {name: (t, f)} (the proposed Doppler of the last history_s seconds of rows)}.
        max_track_points: the track's rows evenly thinned to at most about this many (the
        newest always kept), so that the copy costs the same however long the run."""
        with self._lock:
            names = list(self.names)
            dets = {n: tuple(np.asarray(self._det[n][k], float) for k in ("t", "f", "bt", "bf"))
                    for n in names}
            nrows = len(self._rows_t)
            step = 1 if not max_track_points or nrows <= max_track_points else \
                int(math.ceil(nrows / max_track_points))
            thin = slice(None, None, step)

            def rows(v):
                a = v[thin]
                if step > 1 and (nrows - 1) % step:
                    a = a + v[-1:]
                return np.asarray(a, float)
            t = rows(self._rows_t)
            xy = np.column_stack([rows(self._rows_x), rows(self._rows_y)])
            k = bisect.bisect_left(self._rows_t, self._rows_t[-1] - self.history_s) if nrows else 0
            recent = self._rows_f[k:]
            prop = {n: (np.asarray(self._rows_t[k:], float),
                        np.array([r.get(n, math.nan) for r in recent], float))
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


# The trajectory panel draws at most about this many points of the track (evenly spaced, the
# newest always): the line's cost stays bounded however long the run, its shape stays.
MAX_DRAWN_TRACK_POINTS = 2000


def _make_widget(data, truth, update_hz, title):
    """The QWidget (matplotlib FigureCanvas) and its redraw QTimer; GUI thread only.

    Blitting: the axes, ticks, legends and the truth are drawn into a background once; an
    update restores it and draws only the data lines (a full draw costs ~0.15 CPU-s here, an
    update a few ms). The axes change, and the figure is drawn in full, only when the data
    leave them: the Doppler panel's time axis moves in steps of a sixth of history_s, its
    Doppler axis and the trajectory's limits grow to hold the data (and shrink to fit again at
    each time step)."""
    from PyQt5 import QtCore, QtWidgets
    from matplotlib.backends.backend_qt5agg import FigureCanvasQTAgg as FigureCanvas
    from matplotlib.figure import Figure

    class TrackPlotWidget(QtWidgets.QWidget):
        def __init__(self):
            super().__init__()
            self.data = data
            self.truth = truth
            self.redraws = 0
            self.full_draws = 0
            self._version = -1
            self._bg = None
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
            self.ax_f.set_xlim(0.0, self.data.history_s / 6)
            self.ax_f.set_ylim(-10.0, 10.0)
            self.ax_xy.set_xlabel("x (m)")
            self.ax_xy.set_ylabel("y (m)")
            self.ax_xy.set_title("trajectory", fontsize=9)
            self.ax_xy.set_aspect("equal", adjustable="datalim")
            self.ax_xy.grid(True, alpha=0.3)
            self._lines = {}
            self._animated = []
            fixed = [np.asarray(v, float) for site in data.sites.values() for v in site[:1]]
            if truth is not None:
                self.ax_xy.plot(truth[1][:, 0], truth[1][:, 1], "--", color="0.5", lw=1,
                                label="truth")
                self.truth_dot, = self._animate(self.ax_xy.plot([], [], "o", color="0.5", ms=5))
                fixed.append(truth[1])
            self.track_line, = self._animate(self.ax_xy.plot([], [], "-", color="tab:red",
                                                             lw=1.5, label="track"))
            self.track_dot, = self._animate(self.ax_xy.plot([], [], "o", color="tab:red", ms=6))
            for k, (name, (rx, tx)) in enumerate(data.sites.items()):
                c = _COLORS[k % len(_COLORS)]
                self.ax_xy.plot([rx[0]], [rx[1]], "^", color=c, ms=8, label=name)
            self._legend(self.ax_xy)
            self._xy_fixed = np.vstack([np.reshape(v, (-1, 2)) for v in fixed]) if fixed else None
            self._set_xy_limits(np.zeros((0, 2)))
            for name in data.names:
                self._receiver_lines(name)
            self.canvas.mpl_connect("draw_event", self._on_draw)
            self.timer = QtCore.QTimer(self)
            self.timer.timeout.connect(self.redraw)
            self.timer.start(int(round(1000.0 / update_hz)))

        def _animate(self, artists):
            for a in artists:
                a.set_animated(True)
                self._animated.append(a)
            return artists

        @staticmethod
        def _legend(ax, **kw):
            leg = ax.legend(loc="upper right", fontsize=7, **kw)
            # the legend copies its handles' properties, "animated" too: it belongs to the
            # background
            for h in getattr(leg, "legend_handles", None) or leg.legendHandles:
                h.set_animated(False)

        def _receiver_lines(self, name):
            if name not in self._lines:
                c = _COLORS[len(self._lines) % len(_COLORS)]
                ax = self.ax_f
                self._lines[name] = self._animate((
                    ax.plot([], [], ".", color=c, ms=2, alpha=0.35, label=f"{name} detected")[0],
                    ax.plot([], [], "-", color=c, lw=0.7, alpha=0.6, label=f"{name} baseline")[0],
                    ax.plot([], [], "-", color=c, lw=2.0, label=f"{name} proposed")[0]))
                self._legend(ax, ncol=max(1, len(self._lines)))
                self._bg = None                   # the legend changed: draw in full
            return self._lines[name]

        def _on_draw(self, event):
            """After a full draw (ours, a resize, an expose): keep the background, put the
            data lines back on it."""
            self._bg = self.canvas.copy_from_bbox(self.fig.bbox)
            for a in self._animated:
                self.fig.draw_artist(a)
            self.full_draws += 1

        def _set_xy_limits(self, xy):
            pts = [p for p in (self._xy_fixed, xy) if p is not None and len(p)]
            if not pts:
                return
            p = np.vstack(pts)
            p = p[np.all(np.isfinite(p), axis=1)]
            if not len(p):
                return
            lo, hi = p.min(axis=0), p.max(axis=0)
            pad = 0.08 * max(float(np.max(hi - lo)), 1.0)
            self.ax_xy.set_xlim(lo[0] - pad, hi[0] + pad)
            self.ax_xy.set_ylim(lo[1] - pad, hi[1] + pad)
            self._xy_box = (lo, hi)

        def _doppler_limits(self, t_end, f_all):
            """New (xlim, ylim) of the Doppler panel when the data leave it, else None."""
            lo, hi = self.ax_f.get_xlim()
            y0, y1 = self.ax_f.get_ylim()
            f_lo = float(np.min(f_all)) if len(f_all) else -10.0
            f_hi = float(np.max(f_all)) if len(f_all) else 10.0
            step = self.data.history_s / 6
            new_x = t_end > hi or t_end < lo
            if not (new_x or f_lo < y0 or f_hi > y1):
                return None
            if new_x:
                hi = t_end + step
                lo = max(0.0, hi - self.data.history_s - step)
            pad = 0.05 * max(f_hi - f_lo, 10.0)
            y0, y1 = f_lo - pad, f_hi + pad
            return (lo, hi), (y0, y1)

        def redraw(self):
            snap = self.data.snapshot(MAX_DRAWN_TRACK_POINTS)
            if snap["version"] == self._version:
                return
            self._version = snap["version"]
            t_end, f_all = -math.inf, []
            for name in snap["names"]:
                t, f, bt, bf = snap["detections"][name]
                pt, pf = snap["proposed"][name]
                det_l, base_l, prop_l = self._receiver_lines(name)
                det_l.set_data(t, f)
                base_l.set_data(bt, bf)
                ok = np.isfinite(pf)
                prop_l.set_data(pt[ok], pf[ok])
                f_all += [f, bf, pf[ok]]
                for arr in (t, bt, pt):
                    if len(arr):
                        t_end = max(t_end, float(arr[-1]))
            full = self._bg is None
            if math.isfinite(t_end):
                f_all = np.concatenate(f_all)
                lims = self._doppler_limits(t_end, f_all[np.isfinite(f_all)])
                if lims is not None:
                    self.ax_f.set_xlim(*lims[0])
                    self.ax_f.set_ylim(*lims[1])
                    full = True
            xy, tt = snap["track_xy"], snap["track_t"]
            self.track_line.set_data(xy[:, 0], xy[:, 1])
            if len(xy):
                self.track_dot.set_data(xy[-1:, 0], xy[-1:, 1])
                if self.truth is not None:
                    p = np.asarray(self.truth[2].position(float(tt[-1])), float).ravel()
                    self.truth_dot.set_data(p[:1], p[1:2])
                last = xy[-1]
                lo, hi = getattr(self, "_xy_box", (last, last))
                if np.all(np.isfinite(last)) and (np.any(last < lo) or np.any(last > hi)):
                    self._set_xy_limits(xy)
                    full = True
            if full:
                self.canvas.draw_idle()
            else:
                self.canvas.restore_region(self._bg)
                for a in self._animated:
                    self.fig.draw_artist(a)
                self.canvas.blit(self.fig.bbox)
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
