#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Track rows: CSV schema (strict writer, liberal reader), PMT round trip, the sink block."""

import dataclasses
import importlib
import logging
import os
import tempfile
import time

import pmt
from gnuradio import blocks, gr, gr_unittest

TS = importlib.import_module("gnuradio.bistatic.track_sink")


def row(t, flags=("rx1:interpolated",)):
    return TS.TrackRow(t, 1.5 + t, -2.25, 3.0, 0.125, {"rx1": 12.5, "rx2": -3.75}, tuple(flags))


class qa_track_sink(gr_unittest.TestCase):

    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "track.csv")

    def tearDown(self):
        self.dir.cleanup()

    def test_header_exact(self):
        TS.write_csv(self.path, [row(0.25)], ["rx1", "rx2"])
        with open(self.path) as f:
            self.assertEqual(f.readline().strip(),
                             "time_s,x_m,y_m,vx_mps,vy_mps,doppler_rx1_hz,doppler_rx2_hz,"
                             "abs_time_s,flags")
            # no device time: the absolute time is time_s
            self.assertEqual(f.readline().strip(),
                             "0.25,1.75,-2.25,3.0,0.125,12.5,-3.75,0.25,rx1:interpolated")

    def test_csv_round_trip(self):
        rows = [row(0.25), row(0.3, ("singular_D", "rx2:extrapolated")), row(0.35, ())]
        TS.write_csv(self.path, rows, ["rx1", "rx2"])
        self.assertEqual(TS.read_csv(self.path),
                         [dataclasses.replace(r, abs_time_s=r.time_s) for r in rows])

    def test_absolute_time_column(self):
        # GPS second 1.4e9 + 0.25 s (exact in binary) and + 0.3 s: written to the microsecond
        rows = [dataclasses.replace(row(0.25), abs_time_s=1.4e9 + 0.25),
                dataclasses.replace(row(0.3), abs_time_s=1400000000.3)]
        TS.write_csv(self.path, rows, ["rx1", "rx2"])
        with open(self.path) as f:
            lines = f.read().splitlines()
        self.assertEqual([l.split(",")[7] for l in lines[1:]], ["1400000000.25", "1400000000.3"])
        self.assertEqual([r.abs_time_s for r in TS.read_csv(self.path)],
                         [1400000000.25, 1400000000.3])
        # through the track message too
        back = TS.rows_from_pmt(TS.rows_to_pmt(rows))
        self.assertEqual([r.abs_time_s for r in back], [1400000000.25, 1400000000.3])
        # a file written before the column existed: absolute time = time_s, no warning
        with open(self.path, "w") as f:
            f.write("time_s,x_m,y_m,vx_mps,vy_mps,doppler_rx1_hz,flags\n0.5,1,2,3,4,5,\n")
        with self.assertNoLogs("gnuradio.bistatic.evaluate", logging.WARNING):
            self.assertEqual(TS.read_csv(self.path)[0].abs_time_s, 0.5)

    def test_writer_strict(self):
        with TS.TrackCsvWriter(self.path, ["rx1", "rx2"]) as w:
            bad = row(0.1)
            bad.x_m = float("nan")
            with self.assertRaises(ValueError):
                w.write([bad])
            with self.assertRaises(ValueError):
                w.write([TS.TrackRow(0.1, 0, 0, 0, 0, {"rx1": 1.0, "rx3": 2.0})])
            with self.assertRaises(ValueError):
                w.write([row(0.2, ("a,b",))])
            self.assertEqual(w.rows_written, 0)
        for names in ([], ["rx1", "rx1"], ["a,b"]):
            with self.assertRaises(ValueError):
                TS.TrackCsvWriter(self.path, names)

    def test_reader_liberal(self):
        with open(self.path, "w") as f:
            f.write("time_s,x_m,y_m,vx_mps,vy_mps,doppler_rx1_hz,extra,flags\n")
            f.write("0.5,1,2,3,4,5,zzz,a|b\n")
            f.write("0.6,1,2,3,4,5,zzz,\n")
        with self.assertLogs("gnuradio.bistatic.evaluate", logging.WARNING):
            rows = TS.read_csv(self.path)
        self.assertEqual(len(rows), 2)
        self.assertEqual(rows[0].flags, ("a", "b"))
        self.assertEqual(rows[1].flags, ())
        self.assertEqual(rows[0].doppler_hz, {"rx1": 5.0})
        # a malformed number is an error naming the line, not a row silently dropped
        with open(self.path, "a") as f:
            f.write("0.55,1,oops,3,4,5,zzz,\n")
        with self.assertRaisesRegex(ValueError, "line 4"):
            TS.read_csv(self.path)
        with open(self.path, "w") as f:
            f.write("time_s,x_m\n")
        with self.assertRaises(ValueError):
            TS.read_csv(self.path)

    def test_pmt_round_trip(self):
        rows = [row(0.25), row(0.3, ())]
        self.assertEqual(TS.rows_from_pmt(TS.rows_to_pmt(rows)), rows)
        self.assertEqual(TS.rows_from_pmt(TS.row_to_pmt(rows[0])), rows[:1])
        with self.assertRaises(ValueError):
            TS.rows_from_pmt(pmt.from_long(3))

    def test_block_writes_flushes_and_republishes(self):
        tb = gr.top_block()
        blk = TS.track_sink(self.path, ["rx1", "rx2"])
        dbg = blocks.message_debug()
        tb.msg_connect((blk, "track"), (dbg, "store"))
        tb.start()
        blk._post(pmt.intern("track"), TS.rows_to_pmt([row(0.25), row(0.3)]))
        blk._post(pmt.intern("track"), TS.row_to_pmt(row(0.35)))
        bad = row(0.4)
        bad.y_m = float("inf")
        blk._post(pmt.intern("track"), TS.rows_to_pmt([bad]))
        deadline = time.time() + 5
        while dbg.num_messages() < 2 and time.time() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)
        # flushed per batch: readable while the flowgraph still runs
        self.assertEqual([r.time_s for r in TS.read_csv(self.path)], [0.25, 0.3, 0.35])
        tb.stop()
        tb.wait()
        blk.close()
        self.assertEqual(dbg.num_messages(), 2)
        self.assertEqual(TS.rows_from_pmt(dbg.get_message(0)), [row(0.25), row(0.3)])
        self.assertEqual(blk.num_rejected, 1)


if __name__ == "__main__":
    gr_unittest.run(qa_track_sink)
