#!/usr/bin/env python
# -*- coding: utf-8 -*-
#
# Copyright 2026 gr-bistatic authors.
#
# SPDX-License-Identifier: GPL-3.0-or-later
#
"""Known-answer QA of the CAF + adaptive-threshold detector block."""

import math
import os

import numpy as np
import pmt
from gnuradio import analog, blocks, gr, gr_unittest

try:
    from gnuradio.bistatic import caf_detector, detection
except ImportError:
    import sys
    dirname, filename = os.path.split(os.path.abspath(__file__))
    sys.path.append(os.path.join(dirname, "bindings"))
    from gnuradio.bistatic import caf_detector, detection
from gnuradio.bistatic.testing import main, needs_shared_data, shared_data_dir

FS = 2.5e6
CAPTURE = "f1860_s1.92_g0_1s_strong.bin"
HOP = 125000
C_LIGHT = 299792458.0


def lte_like(n, fs, rng):
    """LTE-like OFDM: QPSK on 150 subcarriers 15 kHz apart, ~1/14 CP, and a
    fixed 'sync' symbol every 5 ms (frame lines at multiples of 200 Hz)."""
    nfft = int(round(fs / 5e3))          # 5 kHz grid; every third bin used
    useful = int(round(fs / 15e3))       # one 15 kHz period
    cp = useful // 14
    sym_len = useful + cp
    nsym = n // sym_len + 2
    bins = np.concatenate([np.arange(1, 76), np.arange(-75, 0)]) * 3
    qpsk = (rng.choice([-1, 1], (nsym, 150)) + 1j * rng.choice([-1, 1], (nsym, 150))) / 2
    per_5ms = int(round(5e-3 * fs / sym_len))
    qpsk[::per_5ms] = qpsk[0]
    grid = np.zeros((nsym, nfft), complex)
    grid[:, bins % nfft] = qpsk
    t = np.fft.ifft(grid, axis=1)[:, :useful]
    x = np.concatenate([t[:, -cp:], t], axis=1).ravel()[:n]
    return (x / np.sqrt(np.mean(np.abs(x) ** 2))).astype(np.complex64)


def noise(n, rng, power=1.0):
    return (np.sqrt(power / 2) * (rng.standard_normal(n) + 1j * rng.standard_normal(n))).astype(
        np.complex64)


def echo(ref, amp, doppler_hz, delay, fs=FS, phase=0.0):
    n = np.arange(len(ref))
    out = np.zeros(len(ref), np.complex64)
    out[delay:] = ref[: len(ref) - delay]
    return (amp * out * np.exp(1j * (2 * np.pi * doppler_hz * n / fs + phase))).astype(np.complex64)


def rx_time_tag(offset, secs, frac):
    t = gr.tag_t()
    t.offset = offset
    t.key = pmt.intern("rx_time")
    t.value = pmt.make_tuple(pmt.from_uint64(secs), pmt.from_double(frac))
    return t


class qa_caf_detector(gr_unittest.TestCase):

    def setUp(self):
        self.tb = gr.top_block()
        self.rng = np.random.default_rng(1234)

    def tearDown(self):
        self.tb = None

    def run_block(self, ref, survs, tags=(), **kw):
        """Vector sources -> detector -> (vector sink, message_debug); decoded hops."""
        fs = kw.pop("sample_rate_hz", FS)
        det = caf_detector(fs, num_surveillance=len(survs), **kw)
        src = blocks.vector_source_c(ref, False, 1, list(tags))
        self.tb.connect(src, (det, 0))
        for i, s in enumerate(survs):
            self.tb.connect(blocks.vector_source_c(s, False), (det, i + 1))
        vsink = blocks.vector_sink_f(det.doppler_bins())
        dbg = blocks.message_debug()
        self.tb.connect(det, vsink)
        self.tb.msg_connect(det, "detections", dbg, "store")
        self.tb.run()
        msgs = [dbg.get_message(i) for i in range(dbg.num_messages())]
        vecs = np.array(vsink.data()).reshape(-1, det.doppler_bins())
        return det, msgs, vecs

    def centre_s(self, det, hop_index, hop_samples=HOP, window_samples=10 * HOP, fs=FS):
        """Window centre: end of the hop, minus the filter delay, minus half a window
        (the first and last decimated samples' centres are D apart less)."""
        dec = int(round(fs / det.decimated_rate_hz()))
        centre = ((hop_index + 1) * hop_samples - 1 - det.group_delay_s() * fs
                  - 0.5 * (window_samples - dec))
        return centre / fs

    # ------------------------------------------------------------------ contract
    def test_000_defaults_and_invalid_parameters(self):
        det = caf_detector(FS)
        self.assertEqual(det.doppler_bins(), 201)
        self.assertAlmostEqual(det.gamma(), 2.6)
        self.assertEqual(det.censor_cells(), 2)
        self.assertAlmostEqual(det.min_doppler_hz(), 2.0)
        self.assertEqual((det.window_s(), det.hop_s(), det.max_doppler_hz(), det.delay_bins(),
                          det.cfar_cells(), det.guard_cells()), (0.5, 0.05, 200.0, 4, 8, 2))
        self.assertEqual(caf_detector(FS, 1, 0.5, 0.05, 37.0).doppler_bins(), 2 * 18 + 1)
        cases = [
            (dict(window_s=0.5, hop_s=0.03), "window_s"),
            (dict(hop_s=0.05 + 1e-7), "hop_s"),
            (dict(max_doppler_hz=FS), "max_doppler_hz"),
            (dict(max_doppler_hz=0.0), "max_doppler_hz"),
            (dict(delay_bins=0), "delay_bins"),
            (dict(gamma=1.0), "gamma"),
            (dict(gamma=13.5), "gamma"),
            (dict(num_surveillance=0), "num_surveillance"),
            (dict(cfar_cells=0), "cfar_cells"),
            (dict(guard_cells=8), "guard_cells"),
            (dict(min_doppler_hz=-1.0), "min_doppler_hz"),
            (dict(censor_cells=12), "censor_cells"),
            (dict(censor_cells=-1), "censor_cells"),
            (dict(gamma=11.5), "gamma"),  # 1 + 2*(8 - 2) - 2 = 11
        ]
        for kw, name in cases:
            with self.assertRaises(ValueError, msg=str(kw)) as cm:
                caf_detector(FS, **kw)
            self.assertIn(name, str(cm.exception), str(kw))
        det.set_gamma(2.5)
        self.assertAlmostEqual(det.gamma(), 2.5)
        with self.assertRaises(ValueError):
            det.set_gamma(0.9)
        self.assertAlmostEqual(det.gamma(), 2.5)
        det.set_min_doppler_hz(6.0)
        self.assertAlmostEqual(det.min_doppler_hz(), 6.0)

    # --------------------------------------------------- Doppler, schema, time
    def test_001_lte_echo_non_integer_bin_and_schema(self):
        n = 15 * HOP
        ref = lte_like(n, FS, self.rng)
        surv = echo(ref, 0.01, 37.3, 2) + echo(ref, 0.003, -121.1, 0) + noise(n, self.rng, 1e-2)
        det, msgs, vecs = self.run_block(ref, [surv])
        self.assertEqual(len(msgs), 15)
        self.assertEqual(vecs.shape, (15, 201))
        self.assertTrue(np.all(np.isfinite(vecs)))
        keys = {pmt.symbol_to_string(pmt.nth(i, pmt.dict_keys(msgs[0])))
                for i in range(pmt.length(pmt.dict_keys(msgs[0])))}
        self.assertEqual(keys, detection._KNOWN_KEYS)
        for i, m in enumerate(msgs):
            d = detection.from_pmt(m)
            self.assertEqual(d.hop_index, i)
            self.assertEqual(d.receiver, "rx1")
            self.assertAlmostEqual(d.time_s, self.centre_s(det, i), delta=1e-9)
            if i < 9:
                self.assertFalse(d.valid)
                self.assertIn("warmup", d.flags)
                self.assertEqual(d.count, 0)
                self.assertTrue(math.isnan(d.baseline_doppler_hz))
                self.assertTrue(np.all(vecs[i] == -150.0))
                continue
            self.assertTrue(d.valid, d.flags)
            self.assertEqual(d.flags, ())
            self.assertEqual(d.num_elements, 1)
            near = np.abs(d.doppler_hz - 37.3)
            k = int(np.argmin(near))
            self.assertLess(near[k], 0.1)
            self.assertEqual(d.delay_samples[k], 2)
            self.assertAlmostEqual(d.magnitude[k], 0.01, delta=0.001)
            self.assertGreaterEqual(d.magnitude[k], d.threshold[k])
            self.assertGreater(d.snr_db[k], 30)
            self.assertLess(np.min(np.abs(d.doppler_hz + 121.1)), 0.1)
            self.assertAlmostEqual(d.baseline_doppler_hz, 37.3, delta=0.1)
            self.assertEqual(d.snapshots.shape, (d.count, 1))
            # the vector is the coarse CAF in dB: its peak at the 37.3 Hz echo's bin
            self.assertEqual(int(np.argmax(vecs[i])) - 100, round(37.3 / 2))
            self.assertAlmostEqual(vecs[i].max(), 20 * np.log10(0.01), delta=1.0)

    @needs_shared_data(CAPTURE)
    def test_002_real_capture_reference(self):
        raw = np.fromfile(os.path.join(shared_data_dir(), CAPTURE), np.uint8, offset=128).astype(np.float32)
        ref = ((raw[0::2] - 127.5) + 1j * (raw[1::2] - 127.5)).astype(np.complex64) / 128
        fs = 1.92e6
        hop = int(0.05 * fs)
        ref = ref[: 20 * hop]
        ref = ref - ref.mean()
        p = np.mean(np.abs(ref) ** 2)
        surv = echo(ref, 0.05, -81.7, 1, fs=fs) + noise(len(ref), self.rng, 1e-3 * p)
        det, msgs, vecs = self.run_block(ref, [surv], sample_rate_hz=fs)
        self.assertEqual(len(msgs), 20)
        for i, m in enumerate(msgs[9:], start=9):
            d = detection.from_pmt(m)
            self.assertTrue(d.valid)
            self.assertLess(np.min(np.abs(d.doppler_hz + 81.7)), 0.1)
            self.assertAlmostEqual(d.baseline_doppler_hz, -81.7, delta=0.1)
            self.assertAlmostEqual(d.time_s, self.centre_s(det, i, hop, 10 * hop, fs), delta=1e-9)

    def test_003_rx_time_tags_and_gap(self):
        n = 30 * HOP
        ref = noise(n, self.rng)
        surv = echo(ref, 0.1, 55.0, 0) + noise(n, self.rng, 0.1)
        t0 = (1_700_000_000, 0.25)
        # a consistent tag (as after a benign retune) must not flag anything
        cons = 5 * HOP + 17
        # a jump of +3 ms at a sample inside hop 12
        gap = 12 * HOP + 4321
        jump = 3e-3
        tags = [rx_time_tag(0, *t0),
                rx_time_tag(cons, t0[0], t0[1] + cons / FS),
                rx_time_tag(gap, t0[0], t0[1] + gap / FS + jump)]
        det, msgs, vecs = self.run_block(ref, [surv], tags)
        hops = [detection.from_pmt(m) for m in msgs]
        self.assertEqual(len(hops), 30)
        for d in hops:
            spans_gap = 12 <= d.hop_index <= 21
            want = t0[0] + t0[1] + self.centre_s(det, d.hop_index)
            if d.hop_index >= 12:
                want += jump   # the time base restarts from the tag
            self.assertAlmostEqual(d.time_s, want, delta=5e-7)  # float64 ulp at 1.7e9 s: 2.4e-7
            if d.hop_index < 9:
                continue
            self.assertEqual("gap" in d.flags, spans_gap, (d.hop_index, d.flags))
            self.assertEqual(d.valid, not spans_gap)
            if spans_gap:
                self.assertEqual(d.count, 0)
                self.assertTrue(np.all(vecs[d.hop_index] == -150.0))
            else:
                self.assertLess(np.min(np.abs(d.doppler_hz - 55.0)), 0.1)

    def test_004_nan_zero_burst_hops(self):
        n = 52 * HOP
        ref = noise(n, self.rng)
        surv = echo(ref, 0.1, -66.6, 1) + noise(n, self.rng, 0.1)
        surv[12 * HOP + 999] = np.nan
        ref[25 * HOP: 26 * HOP] = 0
        surv[38 * HOP + 5000: 38 * HOP + 7000] *= 1e4   # hop power +62 dB
        bad = {12: "nonfinite", 25: "zero", 38: "burst"}
        det, msgs, vecs = self.run_block(ref, [surv])
        self.assertTrue(np.all(np.isfinite(vecs)))
        for m in msgs:
            d = detection.from_pmt(m)
            if d.hop_index < 9:
                continue
            hit = [f for h, f in bad.items() if h <= d.hop_index < h + 10]
            if hit:
                self.assertFalse(d.valid)
                for f in hit:
                    self.assertIn(f, d.flags)
                self.assertEqual(d.count, 0)
            else:
                self.assertTrue(d.valid, (d.hop_index, d.flags))
                self.assertLess(np.min(np.abs(d.doppler_hz + 66.6)), 0.1)
                self.assertAlmostEqual(d.baseline_doppler_hz, -66.6, delta=0.1)

    def test_005_array_snapshots_plane_wave(self):
        # ULA along the x axis (axis_deg = 0), half-wavelength spacing at 1860 MHz,
        # target at 60 deg: element m leads element 0 by 2 pi m d cos(60 deg) / lambda
        lam = C_LIGHT / 1.86e9
        spacing = lam / 2
        angle = math.radians(60.0)
        step = 2 * np.pi * spacing * math.cos(angle) / lam
        n = 12 * HOP
        ref = lte_like(n, FS, self.rng)
        survs = [echo(ref, 0.02, -47.9, 1, phase=m * step) + noise(n, self.rng, 0.01)
                 for m in range(4)]
        det, msgs, vecs = self.run_block(ref, survs)
        checked = 0
        for m in msgs:
            d = detection.from_pmt(m)
            if not d.valid:
                continue
            k = int(np.argmin(np.abs(d.doppler_hz + 47.9)))
            self.assertLess(abs(d.doppler_hz[k] + 47.9), 0.1)
            self.assertEqual(d.num_elements, 4)
            snap = d.snapshots[k]
            phases = np.angle(snap * np.conj(snap[0]))
            want = np.angle(np.exp(1j * step * np.arange(4)))
            np.testing.assert_allclose(np.angle(np.exp(1j * (phases - want))), 0, atol=0.03)
            checked += 1
        self.assertEqual(checked, 3)

    # -------------------------------------------------------- false alarms
    @staticmethod
    def predicted_fa_per_bin(gamma, cells, guard, min_doppler_hz, trials, rng,
                             ndec, delays=4, half=100, bin_hz=2.0, censor=0):
        """Independent numpy model of the noise-only statistic and the paper's
        rule: complex white noise per delay, Hann taper, 2x zero-padded FFT, the
        1/window bins, max over delay, local maximum, beta with guard and notch,
        the `censor` largest neighbours left out."""
        w = 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(ndec) + 0.5) / ndec)
        z = rng.standard_normal((trials, delays, ndec)) + 1j * rng.standard_normal(
            (trials, delays, ndec))
        spec = np.abs(np.fft.fft(z * w, 2 * ndec, axis=2))
        idx = (2 * np.arange(-half, half + 1)) % (2 * ndec)
        a = spec[:, :, idx].max(axis=1)
        f = np.arange(-half, half + 1) * bin_hz
        notch = np.abs(f) < min_doppler_hz - 1e-9
        nb = 2 * half + 1
        total = 0
        eligible = 0
        for k in range(1, nb - 1):
            if notch[k]:
                continue
            eligible += 1
            nbrs = np.sort(np.stack([a[:, kk] for p in range(guard + 1, cells + 1)
                                     for kk in (k - p, k + p) if 0 <= kk < nb and not notch[kk]],
                                    axis=1), axis=1)
            nbrs = nbrs[:, :nbrs.shape[1] - censor]
            beta = gamma * (a[:, k] + nbrs.sum(axis=1)) / (1 + nbrs.shape[1])
            det = (a[:, k] >= beta) & (a[:, k] > a[:, k - 1]) & (a[:, k] >= a[:, k + 1])
            total += det.sum()
        return total / (trials * eligible), eligible

    def test_006_noise_false_alarm_rate_matches_gamma(self):
        # independent windows (hop = window) of noise only; a low gamma so that a
        # minute of noise gives enough false alarms to compare
        fs, seconds, gamma = 250e3, 60, 2.0
        det = caf_detector(fs, 1, 0.5, 0.5, 200.0, 4, gamma, 8, 2, 4.0, "noise")
        head_r = blocks.head(gr.sizeof_gr_complex, int(fs * seconds))
        head_s = blocks.head(gr.sizeof_gr_complex, int(fs * seconds))
        dbg = blocks.message_debug()
        self.tb.connect(analog.noise_source_c(analog.GR_GAUSSIAN, 1.0, 11), head_r, (det, 0))
        self.tb.connect(analog.noise_source_c(analog.GR_GAUSSIAN, 1.0, 12), head_s, (det, 1))
        self.tb.connect(det, blocks.null_sink(gr.sizeof_float * det.doppler_bins()))
        self.tb.msg_connect(det, "detections", dbg, "store")
        self.tb.run()
        hops = [detection.from_pmt(dbg.get_message(i)) for i in range(dbg.num_messages())]
        self.assertEqual(len(hops), seconds * 2)
        self.assertTrue(all(h.valid for h in hops))
        ndec = int(round(0.5 * det.decimated_rate_hz()))
        p_model, eligible = self.predicted_fa_per_bin(gamma, 8, 2, 4.0, 4000,
                                                      np.random.default_rng(5), ndec,
                                                      censor=det.censor_cells())
        count = sum(h.count for h in hops)
        cells = len(hops) * eligible
        p_meas = count / cells
        # binomial band (4 sigma) around the model, plus the model's own error
        sigma = math.sqrt(p_model * (1 - p_model) / cells + p_model * (1 - p_model) / (4000 * eligible))
        print(f"noise only, gamma={gamma}: {count} false alarms in {cells} cells: "
              f"{p_meas:.4g}/bin, model {p_model:.4g} +- {sigma:.2g}")
        self.assertGreater(count, 20)
        self.assertLess(abs(p_meas - p_model), 4 * sigma)

    def test_007_setters_take_effect(self):
        n = 12 * HOP
        ref = noise(n, self.rng)
        surv = echo(ref, 0.1, 3.0, 0) + echo(ref, 0.1, 80.0, 0) + noise(n, self.rng, 0.1)
        det = caf_detector(FS, 1, min_doppler_hz=4.0)
        det.set_min_doppler_hz(0.0)   # the 3 Hz echo is now outside the notch
        src_r = blocks.vector_source_c(ref, False)
        src_s = blocks.vector_source_c(surv, False)
        dbg = blocks.message_debug()
        self.tb.connect(src_r, (det, 0))
        self.tb.connect(src_s, (det, 1))
        self.tb.connect(det, blocks.null_sink(gr.sizeof_float * det.doppler_bins()))
        self.tb.msg_connect(det, "detections", dbg, "store")
        self.tb.run()
        d = detection.from_pmt(dbg.get_message(dbg.num_messages() - 1))
        self.assertLess(np.min(np.abs(d.doppler_hz - 3.0)), 0.1)
        self.assertLess(np.min(np.abs(d.doppler_hz - 80.0)), 0.1)


    def test_008_eos_tag_ends_with_an_eos_message(self):
        n = 12 * HOP
        ref = noise(n, self.rng)
        surv = echo(ref, 0.1, 40.0, 0) + noise(n, self.rng, 0.1)
        eos = gr.tag_t()
        eos.offset, eos.key, eos.value = n - 1, pmt.intern("eos"), pmt.PMT_T
        det, msgs, vecs = self.run_block(ref, [surv], [eos])
        hops = [detection.from_pmt(m) for m in msgs]
        self.assertEqual(len(hops), 13)  # 12 hops, then the end marker
        self.assertTrue(all("eos" not in d.flags for d in hops[:-1]))
        last = hops[-1]
        self.assertEqual(last.flags, ("eos",))
        self.assertFalse(last.valid)
        self.assertEqual(last.count, 0)
        self.assertAlmostEqual(last.time_s, n / FS, places=9)
        self.assertEqual(len(vecs), 12)

    def test_009_nothing_detected_inside_the_notch(self):
        """Default notch (min_doppler_hz 2 Hz): an echo at 1 Hz, stronger than one at 10 Hz,
        is not detected (its skirt in the 2 Hz bin once gave detections at 1.0-1.75 Hz); the
        10 Hz echo is, and no reported frequency, the baseline's included, is inside."""
        n = 20 * HOP
        ref = lte_like(n, FS, self.rng)
        surv = echo(ref, 0.02, 1.0, 1) + echo(ref, 0.01, 10.0, 2, phase=0.7) + noise(n, self.rng, 1e-2)
        det, msgs, vecs = self.run_block(ref, [surv])
        self.assertAlmostEqual(det.min_doppler_hz(), 2.0)
        hops = [detection.from_pmt(m) for m in msgs]
        valid = [d for d in hops if d.valid]
        self.assertGreaterEqual(len(valid), 10)
        for d in valid:
            self.assertTrue(np.all(np.abs(d.doppler_hz) >= 2.0), (d.hop_index, d.doppler_hz))
            self.assertEqual(np.count_nonzero(np.abs(d.doppler_hz - 10.0) < 0.25), 1,
                             (d.hop_index, d.doppler_hz))
            self.assertAlmostEqual(d.baseline_doppler_hz, 10.0, delta=0.25)

    def test_010_raster_rows_carry_rx_time(self):
        """Each |R(f)| vector is tagged rx_time = its window centre (the detections' time_s),
        in the device's time base when the input has one (GPS seconds here)."""
        n = 12 * HOP
        ref = noise(n, self.rng)
        surv = echo(ref, 0.1, 40.0, 0) + noise(n, self.rng, 0.1)
        gps_s, frac = 1_400_000_000, 0.25
        for tags, t0 in (((), 0.0), ((rx_time_tag(0, gps_s, frac),), gps_s + frac)):
            self.tb = gr.top_block()
            det = caf_detector(FS)
            self.tb.connect(blocks.vector_source_c(ref, False, 1, list(tags)), (det, 0))
            self.tb.connect(blocks.vector_source_c(surv, False), (det, 1))
            vsink = blocks.vector_sink_f(det.doppler_bins())
            dbg = blocks.message_debug()
            self.tb.connect(det, vsink)
            self.tb.msg_connect(det, "detections", dbg, "store")
            self.tb.run()
            rows = len(vsink.data()) // det.doppler_bins()
            out = sorted((t for t in vsink.tags() if pmt.symbol_to_string(t.key) == "rx_time"),
                         key=lambda t: t.offset)
            self.assertEqual([t.offset for t in out], list(range(rows)))
            for t in out:
                secs = pmt.to_uint64(pmt.tuple_ref(t.value, 0))
                fr = pmt.to_double(pmt.tuple_ref(t.value, 1))
                d = detection.from_pmt(dbg.get_message(t.offset))
                # relative to t0's whole seconds: GPS seconds + 0.05 s exceed double precision
                whole = int(t0)
                rel = (t0 - whole) + self.centre_s(det, t.offset)
                expected = whole + rel
                if expected >= 0:
                    self.assertTrue(0.0 <= fr < 1.0, fr)
                    self.assertAlmostEqual((secs - whole) + fr, rel, delta=1e-9)
                else:   # a warm-up window before time 0: no negative seconds
                    self.assertEqual(secs, 0)
                    self.assertAlmostEqual(fr, expected, delta=1e-9)
                self.assertAlmostEqual(d.time_s, expected, delta=1e-6)

    def test_011_help_shows_the_header_doxygen(self):
        """help() of the C++ blocks: the headers' Doxygen (brief, and every \\param of make)."""
        from gnuradio import bistatic
        doc = bistatic.caf_detector.__doc__
        self.assertIn("CAF + adaptive-threshold (CFAR) bistatic Doppler detector", doc)
        init = bistatic.caf_detector.__init__.__doc__
        for text in ("sample_rate_hz : input sample rate, Hz",
                     "min_doppler_hz : |f| below this is not detected (canceller notch), Hz",
                     "censor_cells : largest neighbour cells left out of the sum"):
            self.assertIn(text, init)
        self.assertIn('Message output "detections"', doc)          # no escaped quotes
        self.assertIn("2*floor(max_doppler_hz*window_s)+1", bistatic.caf_detector.doppler_bins.__doc__)
        for block, param in ((bistatic.multicit_canceller, "sample_rate_hz :"),
                             (bistatic.recording_source, "data_path : the data file")):
            self.assertGreater(len(block.__doc__ or ""), 200, block)
            self.assertIn(param, block.__init__.__doc__, block)


if __name__ == '__main__':
    main()
