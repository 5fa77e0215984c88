#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The detection message through the real C++ CAF detector: every field of the decoded record
against the synthetic input's known echoes (Doppler, delay, power order, element phases, time),
and the codec's own encoding of that record decodes to the same values with the same PMT types."""

import math

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest

from gnuradio.bistatic import caf_detector, detection
from gnuradio.bistatic.qa_caf_detector import FS, HOP, C_LIGHT, echo, lte_like, noise

STRONG = dict(amp=0.01, doppler_hz=37.3, delay=2)
WEAK = dict(amp=0.003, doppler_hz=-121.1, delay=0)
CARRIER_HZ = 1.86e9
THETA_DEG = 60.0          # the strong echo's angle from the array axis
M = 2


class qa_detection(gr_unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rng = np.random.default_rng(7)
        n = 12 * HOP
        ref = lte_like(n, FS, rng)
        lam = C_LIGHT / CARRIER_HZ
        cls.step = 2 * np.pi * (lam / 2) * math.cos(math.radians(THETA_DEG)) / lam
        survs = [echo(ref, STRONG["amp"], STRONG["doppler_hz"], STRONG["delay"], phase=m * cls.step)
                 + echo(ref, WEAK["amp"], WEAK["doppler_hz"], WEAK["delay"])
                 + noise(n, rng, 1e-2) for m in range(M)]
        tb = gr.top_block()
        cls.det = caf_detector(FS, M, receiver="north")
        tb.connect(blocks.vector_source_c(ref, False), (cls.det, 0))
        for i, s in enumerate(survs):
            tb.connect(blocks.vector_source_c(s, False), (cls.det, i + 1))
        tb.connect(cls.det, blocks.null_sink(gr.sizeof_float * cls.det.doppler_bins()))
        dbg = blocks.message_debug()
        tb.msg_connect(cls.det, "detections", dbg, "store")
        tb.run()
        cls.msgs = [dbg.get_message(i) for i in range(dbg.num_messages())]

    def test_every_field_of_a_valid_hop(self):
        self.assertEqual(len(self.msgs), 12)
        valid = [detection.from_pmt(m) for m in self.msgs[9:]]
        for k, d in enumerate(valid, start=9):
            self.assertEqual(d.receiver, "north")
            self.assertEqual(d.hop_index, k)
            # window centre: the hop's end, less the decimator's delay and half a window
            dec = int(round(FS / self.det.decimated_rate_hz()))
            centre = ((k + 1) * HOP - 1 - self.det.group_delay_s() * FS - 0.5 * (10 * HOP - dec)) / FS
            self.assertAlmostEqual(d.time_s, centre, delta=1e-9)
            self.assertTrue(d.valid)
            self.assertEqual(d.flags, ())
            self.assertEqual(d.num_elements, M)
            self.assertEqual(d.count, 2, d.doppler_hz)
            # both echoes, in the power order (strongest first is not promised: sort by |R|)
            order = np.argsort(-d.magnitude)
            s, w = order
            self.assertAlmostEqual(d.doppler_hz[s], STRONG["doppler_hz"], delta=0.1)
            self.assertAlmostEqual(d.doppler_hz[w], WEAK["doppler_hz"], delta=0.1)
            self.assertEqual(int(d.delay_samples[s]), STRONG["delay"])
            self.assertEqual(int(d.delay_samples[w]), WEAK["delay"])
            # |R| is the echo amplitude (rms over equal elements)
            self.assertAlmostEqual(d.magnitude[s], STRONG["amp"], delta=0.1 * STRONG["amp"])
            self.assertAlmostEqual(d.magnitude[w], WEAK["amp"], delta=0.1 * WEAK["amp"])
            self.assertTrue(np.all((d.threshold > 0) & (d.threshold < d.magnitude)), d.threshold)
            # SNR over the span's median: the two differ by the power ratio, 10.5 dB
            self.assertAlmostEqual(d.snr_db[s] - d.snr_db[w], 20 * math.log10(0.01 / 0.003), delta=1.0)
            self.assertGreater(d.snr_db[w], 15.0)
            self.assertAlmostEqual(d.baseline_doppler_hz, STRONG["doppler_hz"], delta=0.1)
            self.assertAlmostEqual(d.baseline_magnitude, d.magnitude[s], delta=1e-9)
            self.assertEqual(d.snapshots.shape, (2, M))
            # the strong echo's element phases are the plane wave's; the weak one's are equal
            ph = np.angle(d.snapshots[s] * np.conj(d.snapshots[s][0]))
            np.testing.assert_allclose(np.angle(np.exp(1j * (ph - self.step * np.arange(M)))), 0,
                                       atol=0.03)
            ph = np.angle(d.snapshots[w] * np.conj(d.snapshots[w][0]))
            np.testing.assert_allclose(np.angle(np.exp(1j * ph)), 0, atol=0.1)
            self.assertAlmostEqual(float(np.sqrt(np.mean(np.abs(d.snapshots[s]) ** 2))),
                                   d.magnitude[s], delta=0.05 * d.magnitude[s])

    def test_warmup_hops(self):
        for k, m in enumerate(self.msgs[:9]):
            d = detection.from_pmt(m)
            self.assertEqual((d.receiver, d.hop_index, d.valid, d.flags, d.count),
                             ("north", k, False, ("warmup",), 0))
            self.assertTrue(math.isnan(d.baseline_doppler_hz))
            self.assertEqual(d.snapshots.shape, (0, M))

    def test_codec_reencodes_the_detector_message(self):
        for m in self.msgs:
            d = detection.from_pmt(m)
            again = detection.to_pmt(d)
            for key in detection._KNOWN_KEYS:
                a = pmt.dict_ref(m, pmt.intern(key), pmt.PMT_NIL)
                b = pmt.dict_ref(again, pmt.intern(key), pmt.PMT_NIL)
                for pred in (pmt.is_symbol, pmt.is_real, pmt.is_uint64, pmt.is_bool,
                             pmt.is_f64vector, pmt.is_s32vector, pmt.is_c32vector):
                    self.assertEqual(pred(a), pred(b), (key, pred.__name__))
            e = detection.from_pmt(again)
            for f in ("receiver", "time_s", "hop_index", "valid", "flags", "baseline_magnitude"):
                self.assertEqual(getattr(e, f), getattr(d, f), f)
            for f in ("doppler_hz", "magnitude", "threshold", "snr_db", "delay_samples",
                      "snapshots"):
                np.testing.assert_array_equal(getattr(e, f), getattr(d, f), f)
            np.testing.assert_equal(e.baseline_doppler_hz, d.baseline_doppler_hz)


if __name__ == "__main__":
    gr_unittest.run(qa_detection)
