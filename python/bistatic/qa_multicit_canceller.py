#!/usr/bin/env python3
# -*- coding: utf-8 -*-
#
# Copyright 2026 gr-bistatic authors.
#
# SPDX-License-Identifier: GPL-3.0-or-later
#
"""Block QA of the Multi-CIT canceller: known answers on an LTE-like OFDM scene."""

import numpy as np
import pmt
from gnuradio import gr, gr_unittest, blocks

try:
    from gnuradio.bistatic import multicit_canceller
except ImportError:
    import os
    import sys
    dirname, filename = os.path.split(os.path.abspath(__file__))
    sys.path.append(os.path.join(dirname, "bindings"))
    from gnuradio.bistatic import multicit_canceller

# the figure docs/canceller.md guarantees (measured 78-100 dB, i.e. far below the noise)
DOCUMENTED_DEPTH_DB = 70.0


def ofdm(n, nfft=64, used=54, ncp=5, seed=0):
    """Random QPSK on `used` subcarriers (DC skipped), cyclic prefix: LTE-like reference."""
    rng = np.random.default_rng(seed)
    nsym = n // (nfft + ncp) + 1
    k = np.arange(-used // 2, used // 2 + 1)
    k = k[k != 0][:used]
    X = np.zeros((nsym, nfft), complex)
    X[:, k % nfft] = (rng.choice([-1, 1], (nsym, used)) + 1j * rng.choice([-1, 1], (nsym, used))) / np.sqrt(2 * used)
    t = np.fft.ifft(X, axis=1) * nfft
    t = np.concatenate([t[:, -ncp:], t], axis=1).ravel()
    return t[:n].astype(np.complex64)


def delayed(x, d):
    return np.concatenate([np.zeros(d, x.dtype), x[:len(x) - d]])


class qa_multicit_canceller(gr_unittest.TestCase):

    def setUp(self):
        self.tb = gr.top_block()

    def tearDown(self):
        self.tb = None

    def _scene(self, n, seed):
        rng = np.random.default_rng(seed + 1)
        ref = ofdm(n, seed=seed)
        chans, noises, interf = [], [], []
        for m, g in enumerate([1.0, 0.7 * np.exp(1j * 0.9)]):
            i = g * ref + 0.1 * g * delayed(ref, 2) * np.exp(1j * m) + 0.03 * delayed(ref, 7) \
                + 0.01j * delayed(ref, 13)
            p = np.mean(np.abs(i) ** 2)
            w = np.sqrt(p * 10 ** (-55 / 10) / 2) * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
            chans.append((i + w).astype(np.complex64))
            noises.append(w)
            interf.append(i)
        return ref, chans, noises, interf

    def test_001_passthrough_depth_tags(self):
        fs, n = 1e6, 300000
        ref, chans, noises, interf = self._scene(n, 3)
        tag_t = gr.tag_t()
        tag_t.offset = 12345
        tag_t.key = pmt.intern("rx_time")
        tag_t.value = pmt.make_tuple(pmt.from_uint64(1700000000), pmt.from_double(0.25))
        tag_s = gr.tag_t()
        tag_s.offset = 250001
        tag_s.key = pmt.intern("marker")
        tag_s.value = pmt.from_long(7)
        src0 = blocks.vector_source_c(ref.tolist(), False, 1, [tag_t])
        src1 = blocks.vector_source_c(chans[0].tolist(), False, 1, [tag_s])
        src2 = blocks.vector_source_c(chans[1].tolist())
        canc = multicit_canceller(fs, 2, 16, 0.02)
        sinks = [blocks.vector_sink_c() for _ in range(3)]
        for i, src in enumerate([src0, src1, src2]):
            self.tb.connect(src, (canc, i))
            self.tb.connect((canc, i), sinks[i])
        self.tb.run()
        out = [np.array(s.data(), np.complex64) for s in sinks]
        for o in out:  # nothing lost at the end of the stream
            self.assertEqual(len(o), n)
        np.testing.assert_array_equal(out[0], ref)  # reference passed through exactly
        for m in range(2):
            resid = out[m + 1] - noises[m]
            depth = 10 * np.log10(np.mean(np.abs(interf[m]) ** 2) / np.mean(np.abs(resid) ** 2))
            self.assertGreaterEqual(depth, DOCUMENTED_DEPTH_DB, "channel %d depth %.1f dB" % (m + 1, depth))
            inout = 10 * np.log10(np.mean(np.abs(chans[m]) ** 2) / np.mean(np.abs(out[m + 1]) ** 2))
            self.assertGreater(inout, 50.0)  # the output is essentially the 55 dB noise floor
        t0 = [t for t in sinks[0].tags() if pmt.symbol_to_string(t.key) == "rx_time"]
        self.assertEqual(len(t0), 1)
        self.assertEqual(t0[0].offset, 12345)
        self.assertEqual(pmt.to_uint64(pmt.tuple_ref(t0[0].value, 0)), 1700000000)
        t1 = [t for t in sinks[1].tags() if pmt.symbol_to_string(t.key) == "marker"]
        self.assertEqual([t.offset for t in t1], [250001])
        self.assertEqual(len([t for t in sinks[2].tags() if pmt.symbol_to_string(t.key) == "marker"]), 0)

    def test_005_stream_ends_with_its_shortest_input(self):
        # The joint stream ends when one input ends: here the surveillance source has 20000
        # items more than the reference. Every sample the two share must come out, the tail
        # the canceller holds back (its look-ahead) included, whatever the other input does.
        fs, n = 1e6, 200000
        ref, chans, noises, interf = self._scene(n + 20000, 1)
        src0 = blocks.vector_source_c(ref[:n].tolist())
        src1 = blocks.vector_source_c(chans[0].tolist())
        canc = multicit_canceller(fs, 1, 16, 0.02)
        sinks = [blocks.vector_sink_c() for _ in range(2)]
        for i, src in enumerate([src0, src1]):
            self.tb.connect(src, (canc, i))
            self.tb.connect((canc, i), sinks[i])
        self.tb.run()
        out = [np.array(s.data(), np.complex64) for s in sinks]
        self.assertEqual([len(o) for o in out], [n, n])
        np.testing.assert_array_equal(out[0], ref[:n])
        resid = out[1][-5000:] - noises[0][n - 5000:n]  # the held-back tail is cancelled too
        depth = 10 * np.log10(np.mean(np.abs(interf[0][n - 5000:n]) ** 2) / np.mean(np.abs(resid) ** 2))
        self.assertGreater(depth, 40.0)

    def test_006_int16_input_is_the_same_stream(self):
        # sc16 input (int16 I, Q as a ci16 recording or a UHD sc16 source gives it) is read
        # as value / 32768: the outputs must be exactly those of the float input it stands for
        fs, n = 1e6, 200000
        ref, chans, noises, interf = self._scene(n, 2)
        peak = max(np.abs(np.concatenate([ref.view(np.float32)] +
                                         [c.view(np.float32) for c in chans])).max(), 1e-9)
        q = [np.round(x.view(np.float32) / peak * 20000).astype(np.int16) for x in [ref] + chans]
        outs = {}
        for kind in ("fc32", "sc16"):
            tb = gr.top_block()
            canc = multicit_canceller(fs, 2, 16, 0.02, input_type=kind)
            sinks = [blocks.vector_sink_c() for _ in range(3)]
            for i, x in enumerate(q):
                src = (blocks.vector_source_s(x.tolist(), False, 2) if kind == "sc16" else
                       blocks.vector_source_c((x.astype(np.float32) / 32768).view(np.complex64)
                                              .tolist()))
                tb.connect(src, (canc, i))
                tb.connect((canc, i), sinks[i])
            tb.run()
            outs[kind] = [np.array(s.data(), np.complex64) for s in sinks]
        self.assertEqual(multicit_canceller(fs, 2, input_type="sc16").input_type(), "sc16")
        for a, b in zip(outs["fc32"], outs["sc16"]):
            self.assertEqual(len(b), n)
            np.testing.assert_array_equal(a, b)
        # and it cancels: the output is far below the input (55 dB interference-to-noise)
        self.assertGreater(np.mean(np.abs(q[1].astype(float) / 32768) ** 2) /
                           np.mean(np.abs(outs["sc16"][1]) ** 2), 10 ** 4.5)

    def test_002_nan_burst_does_not_poison_later_output(self):
        fs, n = 1e6, 300000
        ref, chans, noises, interf = self._scene(n, 5)
        s = chans[0].copy()
        s[60000:60500] = np.nan
        canc = multicit_canceller(fs, 1, 16, 0.02)
        src0, src1 = blocks.vector_source_c(ref.tolist()), blocks.vector_source_c(s.tolist())
        k0, k1 = blocks.vector_sink_c(), blocks.vector_sink_c()
        self.tb.connect(src0, (canc, 0), k0)
        self.tb.connect(src1, (canc, 1))
        self.tb.connect((canc, 1), k1)
        self.tb.run()
        o = np.array(k1.data())
        bad = ~np.isfinite(o)
        self.assertEqual(int(bad.sum()), 500)  # only where the input is NaN
        resid = o[150000:] - noises[0][150000:]
        depth = 10 * np.log10(np.mean(np.abs(interf[0][150000:]) ** 2) / np.mean(np.abs(resid) ** 2))
        self.assertGreaterEqual(depth, DOCUMENTED_DEPTH_DB)

    def test_003_parameters(self):
        c = multicit_canceller(2.5e6)
        self.assertEqual(c.num_surveillance(), 1)
        self.assertGreaterEqual(c.taps(), 1)
        self.assertGreater(c.cit_s(), 0)
        self.assertEqual(c.doppler_taps(), 0)
        self.assertEqual(c.lead_taps(), 4)
        self.assertEqual(multicit_canceller(1e6, 1, 16, 0.1, 0, 1e-6, 8, 2).lead_taps(), 2)
        self.assertEqual(c.input_type(), "fc32")
        c.set_regularization(1e-3)
        self.assertAlmostEqual(c.regularization(), 1e-3)
        self.assertEqual(c.segment_samples() % 2, 0)
        for kwargs, name in [
            (dict(sample_rate_hz=0.0), "sample_rate_hz"),
            (dict(sample_rate_hz=1e6, num_surveillance=0), "num_surveillance"),
            (dict(sample_rate_hz=1e6, taps=0), "taps"),
            (dict(sample_rate_hz=1e6, cit_s=-0.1), "cit_s"),
            (dict(sample_rate_hz=1e6, taps=64, cit_s=50e-6), "cit_s"),
            (dict(sample_rate_hz=1e6, doppler_taps=-1), "doppler_taps"),
            (dict(sample_rate_hz=1e6, regularization=-1.0), "regularization"),
            (dict(sample_rate_hz=1e6, estimation_decimation=0), "estimation_decimation"),
            (dict(sample_rate_hz=1e6, lead_taps=-1), "lead_taps"),
            # 70 samples span 4*taps = 64 but not 4*(taps + lead_taps) = 80
            (dict(sample_rate_hz=1e6, taps=16, cit_s=70e-6), "cit_s"),
            (dict(sample_rate_hz=1e6, input_type="cf32"), "input_type"),
        ]:
            with self.assertRaises((ValueError, RuntimeError)) as cm:
                multicit_canceller(**kwargs)
            self.assertIn(name, str(cm.exception))
        with self.assertRaises((ValueError, RuntimeError)):
            c.set_regularization(-1.0)

    def test_004_surveillance_leading_the_reference(self):
        # the surveillance leads the reference by 2 samples (cable/trigger offset) plus an echo
        # at 3 samples: lags -2 and 3 must both be in the basis (lead_taps default 4)
        fs, n = 1e6, 300000
        rng = np.random.default_rng(9)
        ref = ofdm(n, seed=9)
        advanced = np.concatenate([ref[2:], np.zeros(2, ref.dtype)])  # s[n] = x[n + 2]
        interf = 0.8 * advanced + 0.1j * delayed(ref, 3)
        p = np.mean(np.abs(interf) ** 2)
        w = np.sqrt(p * 10 ** (-55 / 10) / 2) * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
        surv = (interf + w).astype(np.complex64)
        tag = gr.tag_t()
        tag.offset = 200003
        tag.key = pmt.intern("marker")
        tag.value = pmt.PMT_T
        depths = {}
        for lead in (0, None):
            tb = gr.top_block()
            canc = multicit_canceller(fs, 1, 16, 0.02) if lead is None else \
                multicit_canceller(fs, 1, 16, 0.02, lead_taps=lead)
            src0 = blocks.vector_source_c(ref.tolist())
            src1 = blocks.vector_source_c(surv.tolist(), False, 1, [tag])
            k0, k1 = blocks.vector_sink_c(), blocks.vector_sink_c()
            tb.connect(src0, (canc, 0), k0)
            tb.connect(src1, (canc, 1))
            tb.connect((canc, 1), k1)
            tb.run()
            out0, out1 = np.array(k0.data(), np.complex64), np.array(k1.data(), np.complex64)
            self.assertEqual(len(out0), n)  # nothing lost at the end, also with the lead
            self.assertEqual(len(out1), n)
            np.testing.assert_array_equal(out0, ref)  # passthrough aligned item for item
            self.assertEqual([t.offset for t in k1.tags() if pmt.symbol_to_string(t.key) == "marker"],
                             [200003])
            resid = out1 - w
            depths[lead] = 10 * np.log10(np.mean(np.abs(interf) ** 2) / np.mean(np.abs(resid) ** 2))
        self.assertLess(depths[0], 10.0, "causal taps cannot cancel a lead: %.1f dB" % depths[0])
        self.assertGreaterEqual(depths[None], DOCUMENTED_DEPTH_DB, "lead_taps=4: %.1f dB" % depths[None])


if __name__ == '__main__':
    gr_unittest.run(qa_multicit_canceller)
