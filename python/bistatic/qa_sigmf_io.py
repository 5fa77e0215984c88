#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""SigMF reader/writer and the sigmf_source/sigmf_sink blocks."""

import json
import os
import shutil
import tempfile
import warnings

import numpy as np
import pmt
from gnuradio import gr, gr_unittest, blocks

from gnuradio.bistatic import sigmf_io
from gnuradio.bistatic.sigmf_io import RecordingError, SigmfRecording, SigmfWriter


def test_block(C, n, seed=0):
    rng = np.random.default_rng(seed)
    return (0.1 * (rng.standard_normal((C, n)) + 1j * rng.standard_normal((C, n)))).astype(np.complex64)


class qa_sigmf_io(gr_unittest.TestCase):

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qa_sigmf_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def write(self, name, x, datatype, fs=2.5e6, fc=1.85e9, chunks=3):
        w = SigmfWriter(os.path.join(self.dir, name), fs, fc, x.shape[0], datatype)
        for part in np.array_split(x, chunks, axis=1):
            w.write(part)
        w.close()
        return os.path.join(self.dir, name + ".sigmf-meta")

    def test_round_trip(self):
        x = test_block(5, 10001)
        for dt, tol in (("cf32_le", 0.0), ("ci16_le", 0.5 / 32768 + 1e-9)):
            meta = self.write("r_" + dt, x, dt)
            r = SigmfRecording(meta)
            self.assertEqual((r.datatype, r.num_channels, r.num_surveillance, r.num_samples),
                             (dt, 5, 4, 10001))
            self.assertEqual((r.sample_rate_hz, r.carrier_hz), (2.5e6, 1.85e9))
            y = r.read(0, 20000)
            self.assertEqual(y.shape, (5, 10001))
            self.assertLessEqual(np.max(np.abs(y.view(np.float32) - x.view(np.float32))), tol)
            np.testing.assert_array_equal(r.read(100, 7), y[:, 100:107])
            self.assertEqual(os.path.getsize(r.data_path), 10001 * 5 * sigmf_io.DATATYPES[dt])
            with open(meta) as f:
                m = json.load(f)
            self.assertEqual(m["global"]["core:num_channels"], 5)
            self.assertEqual(m["captures"][0]["core:frequency"], 1.85e9)

    def test_truncate_keeps_the_first_samples(self):
        # an interrupted simulate cuts every receiver's recording to the shortest
        x = test_block(3, 5000)
        for dt in ("cf32_le", "ci16_le"):
            w = SigmfWriter(os.path.join(self.dir, "t_" + dt), 2.5e6, 1.85e9, 3, dt)
            w.write(x)
            with self.assertRaises(RuntimeError):
                w.truncate(10)                       # still open
            w.close()
            w.truncate(1234)
            r = SigmfRecording(os.path.join(self.dir, "t_" + dt + ".sigmf-meta"))
            self.assertEqual(r.num_samples, 1234)
            self.assertEqual(os.path.getsize(r.data_path), 1234 * 3 * sigmf_io.DATATYPES[dt])
            full = self.write("f_" + dt, x, dt)
            np.testing.assert_array_equal(r.read(0, 1234), SigmfRecording(full).read(0, 1234))

    def test_ci16_clips(self):
        x = np.full((2, 10), 2.0 + 0j, np.complex64)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            meta = self.write("clip", x, "ci16_le", chunks=1)
        self.assertTrue(any("clipped" in str(i.message) for i in w))
        self.assertAlmostEqual(SigmfRecording(meta).read(0, 1)[0, 0].real, 32767 / 32768)

    def assertOneLineError(self, path, fragment, **kw):
        with self.assertRaises(RecordingError) as cm:
            SigmfRecording(path, **kw)
        msg = str(cm.exception)
        self.assertNotIn("\n", msg)
        self.assertIn(fragment, msg)
        return msg

    def edit_meta(self, meta, fn):
        with open(meta) as f:
            m = json.load(f)
        fn(m)
        with open(meta, "w") as f:
            json.dump(m, f)

    def test_bad_input(self):
        x = test_block(3, 1000)
        meta = self.write("bad", x, "cf32_le")
        missing = os.path.join(self.dir, "nothere.sigmf-meta")
        msg = self.assertOneLineError(missing, "not found")
        self.assertIn(missing, msg)
        # data file missing
        meta2 = self.write("nodata", x, "cf32_le")
        os.remove(meta2.replace("-meta", "-data"))
        self.assertIn("nodata.sigmf-data", self.assertOneLineError(meta2, "not found"))
        # malformed JSON
        bad = os.path.join(self.dir, "junk.sigmf-meta")
        with open(bad, "w") as f:
            f.write("{not json")
        shutil.copy(meta.replace("-meta", "-data"), bad.replace("-meta", "-data"))
        self.assertIn(bad, self.assertOneLineError(bad, "malformed"))
        # incomplete metadata
        for key, frag in (("core:sample_rate", "core:sample_rate"), ("core:datatype", "core:datatype")):
            m3 = self.write("inc_" + key[5:], x, "cf32_le")
            self.edit_meta(m3, lambda m: m["global"].pop(key))
            self.assertIn(m3, self.assertOneLineError(m3, frag))
        m4 = self.write("nofreq", x, "cf32_le")
        self.edit_meta(m4, lambda m: m["captures"][0].pop("core:frequency"))
        self.assertOneLineError(m4, "core:frequency")
        # datatype we do not read
        m5 = self.write("ri8", x, "cf32_le")
        self.edit_meta(m5, lambda m: m["global"].__setitem__("core:datatype", "ri8"))
        self.assertIn(m5, self.assertOneLineError(m5, "not supported"))
        # truncated data: says how many samples are there
        m6 = self.write("trunc", x, "cf32_le")
        d6 = m6.replace("-meta", "-data")
        with open(d6, "r+b") as f:
            f.truncate(400 * 3 * 8 + 5)
        msg = self.assertOneLineError(m6, "truncated")
        self.assertIn("1000", msg)
        self.assertIn("400", msg)
        self.assertIn(d6, msg)
        # a one-channel recording where reference + surveillance are needed
        m7 = self.write("one", test_block(1, 100), "cf32_le", chunks=1)
        self.assertOneLineError(m7, "need at least 2", min_channels=2)
        # writer parameters are checked
        with self.assertRaises(ValueError):
            SigmfWriter(os.path.join(self.dir, "w"), 2.5e6, 1.85e9, 2, "cu8")
        with self.assertRaises(ValueError):
            SigmfWriter(os.path.join(self.dir, "w"), -1, 1.85e9, 2, "cf32_le")

    def test_nan_passes_through_with_one_warning(self):
        x = test_block(2, 1000)
        x[1, 10] = np.nan
        meta = self.write("nan", x, "cf32_le", fs=1000.0, chunks=1)
        r = SigmfRecording(meta)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            a = r.read(0, 500)
            r.read(0, 500)
        self.assertTrue(np.isnan(a[1, 10]))
        self.assertEqual(sum("NaN" in str(i.message) for i in w), 1)

    def test_source_counts_nonfinite_as_it_streams(self):
        # NaN at frames 10 (channel 1), 700 (channel 0, imaginary) and Inf at 701: three frames,
        # the first at 10 ms (1 kHz); nothing is known before the samples are read
        x = test_block(2, 1000)
        x[1, 10] = np.nan
        x[0, 700] = complex(0.0, np.nan)
        x[1, 701] = np.inf
        meta = self.write("nan_src", x, "cf32_le", fs=1000.0)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            src = sigmf_io.sigmf_source(meta)
            self.assertEqual(w, [])           # no scan before the run
        self.assertEqual(src.nonfinite_samples(), 0)
        tb = gr.top_block()
        sinks = [blocks.vector_sink_c() for _ in range(2)]
        for c, snk in enumerate(sinks):
            tb.connect((src, c), snk)
        tb.run()
        self.assertEqual(src.nonfinite_samples(), 3)
        self.assertEqual(src.source.first_nonfinite_sample(), 10)
        self.assertTrue(np.isnan(sinks[1].data()[10]))  # passed through
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            src.warn_nonfinite()
        self.assertEqual(len(w), 1)
        self.assertTrue(issubclass(w[0].category, sigmf_io.NonFiniteSamplesWarning))
        self.assertIn("from 0.010 s", str(w[0].message))
        self.assertIn("nan_src.sigmf-data", str(w[0].message))
        # a clean recording: no warning
        meta = self.write("clean_src", test_block(2, 1000), "cf32_le", fs=1000.0)
        src = sigmf_io.sigmf_source(meta)
        tb = gr.top_block()
        for c in range(2):
            tb.connect((src, c), blocks.null_sink(gr.sizeof_gr_complex))
        tb.run()
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            src.warn_nonfinite()
        self.assertEqual((src.nonfinite_samples(), w), (0, []))

    def edit_meta(self, meta, edit):
        with open(meta) as f:
            m = json.load(f)
        edit(m)
        with open(meta, "w") as f:
            json.dump(m, f)

    def test_datetime_becomes_rx_time_tag(self):
        # 2026-05-01T12:00:00.25Z is 1777636800 + 0.25 s Unix time (date -u -d ... +%s)
        meta = self.write("dt", test_block(2, 5000), "ci16_le", fs=1000.0)
        self.edit_meta(meta, lambda m: m["captures"][0].update(
            {"core:datetime": "2026-05-01T12:00:00.250000000Z"}))
        r = SigmfRecording(meta)
        self.assertEqual(r.start_time, (1777636800, 0.25))
        for rx_time, expect in ((True, [(0, 1777636800, 0.25)]), (False, [])):
            src = sigmf_io.sigmf_source(meta, rx_time=rx_time)
            tb = gr.top_block()
            sinks = [blocks.vector_sink_c() for _ in range(2)]
            for c, snk in enumerate(sinks):
                tb.connect((src, c), snk)
            tb.run()
            for snk in sinks:
                tags = [(t.offset, pmt.to_uint64(pmt.tuple_ref(t.value, 0)),
                         pmt.to_double(pmt.tuple_ref(t.value, 1)))
                        for t in snk.tags() if pmt.symbol_to_string(t.key) == "rx_time"]
                self.assertEqual(tags, expect)

    def test_aligned_start_times(self):
        metas = [self.write(f"al{k}", test_block(2, 2000), "ci16_le", fs=1000.0) for k in range(2)]
        recs = lambda: [SigmfRecording(m) for m in metas]
        self.assertIsNone(sigmf_io.aligned_start_times(recs()))  # neither has a time: silent
        self.edit_meta(metas[0], lambda m: m["captures"][0].update(
            {"core:datetime": "2026-05-01T12:00:00Z"}))
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            self.assertIsNone(sigmf_io.aligned_start_times(recs()))
        self.assertEqual(len(w), 1)
        self.assertIn("al1.sigmf-meta: no core:datetime", str(w[0].message))
        # 2 s long each: 1.5 s later overlaps, 2.5 s later does not
        self.edit_meta(metas[1], lambda m: m["captures"][0].update(
            {"core:datetime": "2026-05-01T12:00:01.5Z"}))
        self.assertEqual(sigmf_io.aligned_start_times(recs()),
                         [(1777636800, 0.0), (1777636801, 0.5)])
        self.edit_meta(metas[1], lambda m: m["captures"][0].update(
            {"core:datetime": "2026-05-01T12:00:02.5Z"}))
        with self.assertRaises(RecordingError) as cm:
            sigmf_io.aligned_start_times(recs())
        self.assertIn("do not overlap", str(cm.exception))
        self.assertIn("0.500 s after", str(cm.exception))

    def test_retune_refused_and_subrange_annotation_ignored(self):
        meta = self.write("retune", test_block(2, 3000), "ci16_le")
        self.edit_meta(meta, lambda m: m["captures"].append(
            {"core:sample_start": 1000, "core:frequency": 1.86e9}))
        with self.assertRaises(RecordingError) as cm:
            SigmfRecording(meta)
        self.assertIn("retune", str(cm.exception))
        self.assertIn("retune.sigmf-meta", str(cm.exception))
        # a later capture at the same frequency (e.g. a new timestamp) is fine
        self.edit_meta(meta, lambda m: m["captures"][1].update({"core:frequency": 1.85e9}))
        self.assertEqual(SigmfRecording(meta).num_samples, 3000)
        # another tool's "recording" annotation over samples 500..1499: the file is 3000 long
        meta = self.write("sub", test_block(2, 3000), "ci16_le")

        def other_tool(m):
            m["global"]["core:recorder"] = "another recorder"
            m["annotations"] = [{"core:sample_start": 500, "core:sample_count": 1000,
                                 "core:label": "recording"}]
        self.edit_meta(meta, other_tool)
        self.assertEqual(SigmfRecording(meta).num_samples, 3000)

    def test_archive_said_not_read(self):
        import tarfile
        meta = self.write("arch", test_block(2, 100), "ci16_le")
        archive = os.path.join(self.dir, "arch.sigmf")
        with tarfile.open(archive, "w") as t:
            t.add(meta, "arch/arch.sigmf-meta")
        with self.assertRaises(RecordingError) as cm:
            SigmfRecording(archive)
        self.assertIn("arch.sigmf: SigMF archives are not read", str(cm.exception))

    def test_writer_time_hw_author(self):
        x = test_block(2, 2000)
        w = SigmfWriter(os.path.join(self.dir, "wt"), 1000.0, 1.85e9, 2, "ci16_le",
                        start_time=(1777636800, 0.125), hw="USRP-2953R", author="site A")
        w.write(x)
        w.close()
        with open(w.meta_path) as f:
            m = json.load(f)
        self.assertEqual(m["captures"][0]["core:datetime"], "2026-05-01T12:00:00.125000000Z")
        self.assertEqual((m["global"]["core:hw"], m["global"]["core:author"]),
                         ("USRP-2953R", "site A"))
        self.assertEqual(SigmfRecording(w.meta_path).start_time, (1777636800, 0.125))

    def test_sink_datetime_from_rx_time(self):
        # a device stream: rx_time (GPS seconds 1400000000 + 0.5 s) on its sample 100 at 1 kHz,
        # so sample 0 was at 1400000000.4 s: 2014-05-13T16:53:20.4Z
        x = test_block(1, 1000)[0]
        tag = gr.tag_utils.python_to_tag((100, pmt.intern("rx_time"), pmt.make_tuple(
            pmt.from_uint64(1400000000), pmt.from_double(0.5)), pmt.intern("src")))
        tb = gr.top_block()
        src = blocks.vector_source_c(x.tolist(), False, 1, [tag])
        snk = sigmf_io.sigmf_sink(os.path.join(self.dir, "dev"), 1000.0, 1.85e9, 2,
                                  hw="USRP-2953R")
        tb.connect(src, (snk, 0))
        tb.connect(blocks.vector_source_c(x.tolist()), (snk, 1))
        tb.run()
        snk.close()
        with open(snk.meta_path) as f:
            m = json.load(f)
        self.assertEqual(m["captures"][0]["core:datetime"], "2014-05-13T16:53:20.400000000Z")
        self.assertEqual(m["global"]["core:hw"], "USRP-2953R")

    def test_source_block_eos(self):
        x = test_block(3, 12345)
        meta = self.write("src", x, "ci16_le")
        tb = gr.top_block()
        src = sigmf_io.sigmf_source(meta)
        sinks = [blocks.vector_sink_c() for _ in range(3)]
        for c, s in enumerate(sinks):
            tb.connect((src, c), s)
        tb.run()
        ref = SigmfRecording(meta).read(0, 12345)
        for c, s in enumerate(sinks):
            np.testing.assert_array_equal(np.array(s.data(), np.complex64), ref[c])
            tags = [t for t in s.tags() if pmt.symbol_to_string(t.key) == "eos"]
            self.assertEqual([t.offset for t in tags], [12344])
            self.assertTrue(pmt.equal(tags[0].value, pmt.PMT_T))
        with self.assertRaises(RecordingError):
            sigmf_io.sigmf_source(os.path.join(self.dir, "none.sigmf-meta"))

    def test_source_block_int16_output(self):
        # output_type sc16: the file's int16 I, Q as they are (value / 32768 is what fc32
        # gives), with the same "eos"; a cf32 recording cannot be played as sc16
        x = test_block(3, 5000)
        meta = self.write("s16", x, "ci16_le")
        tb = gr.top_block()
        src = sigmf_io.sigmf_source(meta, output_type="sc16")
        sinks = [blocks.vector_sink_s(2) for _ in range(3)]
        for c, s in enumerate(sinks):
            tb.connect((src, c), s)
        tb.run()
        ref = SigmfRecording(meta).read(0, 5000)
        for c, s in enumerate(sinks):
            iq = np.array(s.data(), np.int16).astype(np.float32) / 32768
            np.testing.assert_array_equal(iq.view(np.complex64), ref[c])
            self.assertEqual([t.offset for t in s.tags() if pmt.symbol_to_string(t.key) == "eos"],
                             [4999])
        f32 = self.write("f32", x, "cf32_le")
        with self.assertRaisesRegex(RecordingError, "cf32_le samples, output type sc16"):
            sigmf_io.sigmf_source(f32, output_type="sc16")
        # "native": each recording's own sample type
        self.assertEqual(sigmf_io.sigmf_source(meta, output_type="native").output_type, "sc16")
        self.assertEqual(sigmf_io.sigmf_source(f32, output_type="native").output_type, "fc32")
        with self.assertRaisesRegex(ValueError, "output_type"):
            sigmf_io.sigmf_source(meta, output_type="ci16")

    def test_recording_source_cf32_repeat_and_errors(self):
        from gnuradio.bistatic import recording_source
        # 2 channels take the one-pass de-interleave, 3 the general one; an odd length and a
        # NaN in the last frame reach the odd frame left over by the 2-frame steps
        for C in (2, 3):
            x = test_block(C, 1001)
            x[C - 1, 1000] = complex(np.nan, 0.0)
            meta = self.write(f"raw{C}", x, "cf32_le")
            data = meta.replace(".sigmf-meta", ".sigmf-data")
            tb = gr.top_block()
            src = recording_source(data, C, False, 1001, True)  # loops forever
            head = [blocks.head(gr.sizeof_gr_complex, 2500) for _ in range(C)]
            sinks = [blocks.vector_sink_c() for _ in range(C)]
            for c in range(C):
                tb.connect((src, c), head[c], sinks[c])
            tb.run()
            for c, s in enumerate(sinks):
                np.testing.assert_array_equal(np.array(s.data(), np.complex64),
                                              np.tile(x[c].astype(np.complex64), 3)[:2500])
                self.assertEqual([t for t in s.tags() if pmt.symbol_to_string(t.key) == "eos"],
                                 [])
            self.assertEqual(src.first_nonfinite_sample(), 1000)
            # frame 1000 once per full play (the source runs ahead of the heads)
            self.assertEqual(src.nonfinite_samples(), src.samples_played() // 1001)
            self.assertGreaterEqual(src.nonfinite_samples(), 2)
        x = test_block(3, 1000)
        meta = self.write("raw", x, "cf32_le")
        data = meta.replace(".sigmf-meta", ".sigmf-data")
        with self.assertRaisesRegex(RuntimeError, "shorter"):
            recording_source(data, 3, False, 1001)
        with self.assertRaisesRegex(RuntimeError, "nothere"):
            recording_source(os.path.join(self.dir, "nothere.sigmf-data"), 3, False, 10)
        with self.assertRaisesRegex(ValueError, "needs a ci16 recording"):
            recording_source(data, 3, False, 1000, False, "sc16")

    def test_sink_write_error_is_kept_not_raised(self):
        import errno

        def full(_):
            raise OSError(errno.ENOSPC, "No space left on device")
        tb = gr.top_block()
        src = blocks.vector_source_c([0j] * 10000)
        snk = sigmf_io.sigmf_sink(os.path.join(self.dir, "full"), 2.5e6, 1.85e9, 1, "cf32_le")
        snk.writer.write = full
        tb.connect(src, snk)
        tb.run()  # ends: the sink gave up instead of raising in the scheduler thread
        self.assertIn("full.sigmf-data", snk.error)
        self.assertIn("No space left", snk.error)

    def test_sink_block(self):
        x = test_block(3, 5000)
        tb = gr.top_block()
        srcs = [blocks.vector_source_c(x[c].tolist()) for c in range(3)]
        path = os.path.join(self.dir, "sink")
        snk = sigmf_io.sigmf_sink(path, 1.92e6, 1.87e9, 3, "cf32_le")
        for c, s in enumerate(srcs):
            tb.connect(s, (snk, c))
        tb.run()
        snk.close()  # no eos tag from vector sources: complete the metadata by hand
        r = SigmfRecording(path + ".sigmf-meta")
        self.assertEqual((r.num_samples, r.sample_rate_hz, r.carrier_hz), (5000, 1.92e6, 1.87e9))
        np.testing.assert_array_equal(r.read(0, 5000), x)


if __name__ == "__main__":
    gr_unittest.run(qa_sigmf_io)
