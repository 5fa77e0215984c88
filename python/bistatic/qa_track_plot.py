#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""track_plot: buffers (no Qt), message decoding through the block's handlers, the widget's
redraw offscreen."""

import math
import os
import time
import unittest

import numpy as np
import pmt
from gnuradio import gr, gr_unittest

from gnuradio.bistatic import detection, track_plot as track_plot_block
from gnuradio.bistatic.track_plot import TrackPlotData, truth_path
from gnuradio.bistatic.track_sink import TrackRow, rows_to_pmt

RX = [{"name": "rx1", "position_m": [0.0, 0.0], "illuminator_m": [-140.0, 145.0],
       "carrier_hz": 1.85e9, "num_elements": 1, "array": None},
      {"name": "rx2", "position_m": [40.0, 0.0], "illuminator_m": [190.0, 160.0],
       "carrier_hz": 1.87e9, "num_elements": 1, "array": None}]


def det(rx, t, dopplers, baseline, valid=True, flags=()):
    n = len(dopplers)
    return detection.Detections(receiver=rx, time_s=t, valid=valid, flags=flags,
                                doppler_hz=np.array(dopplers, float),
                                magnitude=np.ones(n), threshold=np.ones(n), snr_db=np.ones(n),
                                baseline_doppler_hz=baseline,
                                snapshots=np.zeros((n, 1), np.complex64))


def row(t, x, y, f1, f2):
    return TrackRow(t, x, y, 1.0, 0.0, {"rx1": f1, "rx2": f2}, ())


class qa_track_plot(gr_unittest.TestCase):
    def test_detections_are_buffered_per_receiver(self):
        d = TrackPlotData(RX)
        d.add_detections(det("rx1", 1.0, [12.5, -40.0], 12.5))
        d.add_detections(det("rx2", 1.0, [], math.nan))                     # nothing detected
        d.add_detections(det("rx1", 1.05, [], math.nan, valid=False, flags=("warmup",)))
        d.add_detections(det("rx1", 1.1, [], math.nan, valid=False, flags=("eos",)))
        d.add_detections(det("rx3", 1.1, [7.0], 7.0))                       # a new receiver
        s = d.snapshot()
        self.assertEqual(s["names"], ["rx1", "rx2", "rx3"])
        t, f, bt, bf = s["detections"]["rx1"]
        np.testing.assert_array_equal(t, [1.0, 1.0])
        np.testing.assert_array_equal(f, [12.5, -40.0])
        np.testing.assert_array_equal(bf, [12.5])
        self.assertEqual(len(s["detections"]["rx2"][3]), 0)                 # NaN baseline dropped
        self.assertEqual(d.detections_received, 5)

    def test_rows_append_and_republished_batches_replace(self):
        d = TrackPlotData(["rx1", "rx2"])
        d.add_rows([row(0.05 * k, k, 2 * k, 10.0 + k, -5.0) for k in range(10)])
        d.add_rows([row(0.05 * k, 100 + k, 0, 1.0, 2.0) for k in range(5, 12)])
        s = d.snapshot()
        self.assertEqual(len(s["track_t"]), 12)
        np.testing.assert_allclose(s["track_xy"][4], [4, 8])
        np.testing.assert_allclose(s["track_xy"][5], [105, 0])              # replaced from 0.25 s
        t, f = s["proposed"]["rx1"]
        np.testing.assert_allclose(f[:5], [10, 11, 12, 13, 14])
        np.testing.assert_allclose(f[5:], 1.0)
        self.assertEqual(d.rows_received, 17)

    def test_history_limits_the_doppler_buffer(self):
        d = TrackPlotData(["rx1"], history_s=10.0)
        for k in range(3000):
            d.add_detections(det("rx1", 0.05 * k, [1.0], 1.0))
        t = d.snapshot()["detections"]["rx1"][0]
        self.assertLess(len(t), 3000)
        self.assertGreaterEqual(t[0], 0.05 * 2999 - 10.0 - 1000 * 0.05 - 1e-9)
        self.assertAlmostEqual(t[-1], 0.05 * 2999)

    def test_bad_parameters(self):
        with self.assertRaises(ValueError):
            TrackPlotData(["rx1"], history_s=0)
        with self.assertRaises(ValueError):
            track_plot_block(RX, truth="circle")
        with self.assertRaises(ValueError):
            track_plot_block(RX, update_hz=0)

    def test_truth_path_is_the_preset(self):
        t, xy, traj = truth_path("u-shape")
        np.testing.assert_allclose(xy[0], [-5, 44], atol=1e-6)
        self.assertGreater(t[-1], 20)
        self.assertIsNone(truth_path(""))

    def test_block_handlers_decode_messages(self):
        blk = track_plot_block(RX, truth="u-shape")
        blk.handle_detections(detection.to_pmt(det("rx2", 2.0, [33.0], 33.0)))
        blk.handle_track(rows_to_pmt([row(2.0, 1.0, 2.0, 3.0, 33.0)]))
        blk.handle_track(pmt.intern("junk"))
        blk.handle_detections(pmt.intern("junk"))
        self.assertEqual(blk.detections_received, 1)
        self.assertEqual(blk.rows_received, 1)
        self.assertEqual(blk.data.num_bad, 2)

    def test_messages_through_a_flowgraph(self):
        blk = track_plot_block(RX)
        tb = gr.top_block()
        src = _MessageSource([detection.to_pmt(det("rx1", 0.5 + 0.05 * k, [5.0], 5.0))
                              for k in range(20)])
        tb.msg_connect(src, "out", blk, "detections")
        tb.start()
        deadline = time.monotonic() + 10
        while blk.detections_received < 20 and time.monotonic() < deadline:
            time.sleep(0.02)
        tb.stop()
        tb.wait()
        self.assertEqual(blk.detections_received, 20)

    def test_widget_redraws_offscreen(self):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
        from PyQt5 import QtWidgets
        app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
        blk = track_plot_block(RX, truth="u-shape", update_hz=20)
        w = blk.qwidget()
        self.assertIs(blk.qwidget(), w)
        blk.data.add_detections(det("rx1", 1.0, [12.0], 12.0))
        blk.data.add_rows([row(1.0, -5.0, 41.0, 12.0, -3.0), row(1.05, -5.0, 40.9, 12.1, -3.1)])
        w.redraw()
        self.assertEqual(w.redraws, 1)
        w.redraw()                                   # nothing new: no redraw
        self.assertEqual(w.redraws, 1)
        prop = w._lines["rx1"][2].get_data()
        np.testing.assert_allclose(prop[1], [12.0, 12.1])
        np.testing.assert_allclose(w.track_dot.get_data()[1], [40.9])
        blk.data.add_rows([row(1.1, -5.0, 40.8, 12.2, -3.2)])
        t_end = time.monotonic() + 2
        while w.redraws < 2 and time.monotonic() < t_end:   # the QTimer redraws
            app.processEvents()
            time.sleep(0.01)
        self.assertEqual(w.redraws, 2)
        w.close()


class qa_track_plot_cost(gr_unittest.TestCase):
    """The GUI's redraw must cost the same whatever the run's length."""

    def test_snapshot_thins_the_track_and_keeps_the_newest(self):
        data = TrackPlotData(RX, history_s=5.0)
        data.add_rows([row(0.05 * k, float(k), 0.0, 1.0, 2.0) for k in range(10001)])
        full = data.snapshot()
        thin = data.snapshot(max_track_points=2000)
        self.assertEqual(len(full["track_xy"]), 10001)
        self.assertLessEqual(len(thin["track_xy"]), 2001)
        self.assertGreater(len(thin["track_xy"]), 1000)
        self.assertEqual(thin["track_xy"][-1, 0], 10000.0)       # the newest row
        self.assertEqual(thin["track_t"][-1], full["track_t"][-1])
        np.testing.assert_array_equal(np.diff(thin["track_xy"][:-1, 0]), 6.0)   # every 6th
        # the proposed Doppler keeps every row of the history
        self.assertEqual(len(thin["proposed"]["rx1"][0]), 101)

    def test_redraws_blit_until_the_data_leave_the_axes(self):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
        from PyQt5 import QtWidgets
        app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
        blk = track_plot_block(RX, truth="u-shape", update_hz=1, history_s=60.0)
        w = blk.qwidget()
        w.timer.stop()
        w.show()
        app.processEvents()

        def step(t):
            blk.data.add_detections(det("rx1", t, [12.0, -40.0], 12.0))
            blk.data.add_rows([row(t, -5.0, 41.0 - t, 12.0, -3.0)])
            w.redraw()
            app.processEvents()
        step(0.5)
        full = w.full_draws
        self.assertGreaterEqual(full, 1)
        for k in range(1, 40):                     # 0.5 .. 8.3 s: inside the first 10 s axis
            step(0.5 + 0.2 * k)
        self.assertEqual(w.full_draws, full)       # blitted, no full draw
        self.assertEqual(w.redraws, 40)
        np.testing.assert_allclose(w.track_dot.get_data()[1], [41.0 - 8.3])
        step(10.5)                                  # the time axis moves on: one full draw
        self.assertEqual(w.full_draws, full + 1)
        lo, hi = w.ax_f.get_xlim()
        self.assertLess(lo, 10.5)
        self.assertGreater(hi, 10.5)
        blk.data.add_detections(det("rx1", 10.6, [180.0], 12.0))   # outside the Doppler axis
        w.redraw()
        app.processEvents()
        self.assertEqual(w.full_draws, full + 2)
        self.assertGreater(w.ax_f.get_ylim()[1], 180.0)
        w.close()


class _MessageSource(gr.basic_block):
    """Publishes its messages once started (a test stand-in for the CAF detectors)."""

    def __init__(self, msgs):
        gr.basic_block.__init__(self, name="msg_source", in_sig=None, out_sig=None)
        self.msgs = msgs
        self.message_port_register_out(pmt.intern("out"))

    def start(self):
        for m in self.msgs:
            self.message_port_pub(pmt.intern("out"), m)
        return True


if __name__ == "__main__":
    gr_unittest.run(qa_track_plot)
