#!/usr/bin/env python3
# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of the USRP-2953R front end without hardware.

Only addr=127.0.0.1 is ever handed to UHD: nothing is sent beyond the host.
"""

import importlib
import time
import unittest

import numpy as np
import pmt
from gnuradio import blocks, gr, gr_unittest

# The package exports the block class under the module's name (for GRC):
# take the module itself from the import system.
fe = importlib.import_module("gnuradio.bistatic.usrp_frontend")

LOOPBACK = "type=x300,addr=127.0.0.1"


class RatePlanTest(gr_unittest.TestCase):
    def test_default_plan(self):
        p = fe.RatePlan(200e6, 3.125e6, 2.5e6, 2.5e6)
        self.assertEqual(p.ddc_decimation, 64)
        self.assertEqual((p.interpolation, p.decimation), (4, 5))
        self.assertEqual(p.output_rate_hz, 2.5e6)
        self.assertGreater(len(p.taps), 20)
        self.assertAlmostEqual(p.group_delay_s, (len(p.taps) - 1) / 2 / 12.5e6)

    def test_direct_rate_has_no_filter(self):
        p = fe.RatePlan(200e6, 2.5e6, 2.5e6, 2.5e6)
        self.assertEqual(p.ddc_decimation, 80)
        self.assertEqual(p.taps, ())
        p = fe.RatePlan(200e6, 2.5e6, 2.5e6, 2.0e6)  # narrower: a filter, no rate change
        self.assertEqual((p.interpolation, p.decimation), (1, 1))
        self.assertGreater(len(p.taps), 20)

    def test_integer_decimation(self):
        p = fe.RatePlan(200e6, 5e6, 2.5e6, 2.5e6)
        self.assertEqual((p.ddc_decimation, p.interpolation, p.decimation), (40, 1, 2))

    def test_bad_rates(self):
        with self.assertRaisesRegex(ValueError, "input_rate_hz=3e\\+06.*integer"):
            fe.RatePlan(200e6, 3e6, 2.5e6, 2.5e6)
        with self.assertRaisesRegex(ValueError, "exceeds input_rate_hz"):
            fe.RatePlan(200e6, 2.5e6, 3.125e6, 2.5e6)
        with self.assertRaisesRegex(ValueError, "channel_bandwidth_hz"):
            fe.RatePlan(200e6, 3.125e6, 2.5e6, 3e6)
        with self.assertRaisesRegex(ValueError, "output_rate_hz"):
            fe.RatePlan(200e6, 3.125e6, 2.5e6 * 0.7071, 1e5)

    def test_device_args(self):
        a = fe.full_device_args("addr=10.0.0.2")
        self.assertEqual(fe.parse_device_args(a),
                         {"addr": "10.0.0.2", "type": "x300", "master_clock_rate": "2e+08"})
        a = fe.full_device_args("type=x300,addr=10.0.0.2,master_clock_rate=184.32e6")
        self.assertEqual(fe.master_clock_hz(a), 184.32e6)
        # No addr: UHD would broadcast; refused before UHD is called.
        with self.assertRaisesRegex(ValueError, "addr="):
            fe.full_device_args("type=x300")

    def test_start_times(self):
        self.assertEqual(fe.whole_second_start(12.3, 1.0), 14.0)
        self.assertEqual(fe.whole_second_start(0.0, 1.0), 1.0)
        self.assertFalse(fe.start_was_late(14.0, 12.5))
        self.assertTrue(fe.start_was_late(14.0, 13.99))
        self.assertTrue(fe.start_was_late(14.0, 20.0))


class ChannelChainTest(gr_unittest.TestCase):
    """The filter/resampler keeps the band, rejects outside it, and carries rx_time."""

    def run_chain(self, plan, signal, tags):
        tb = gr.top_block()
        src = blocks.vector_source_c(signal.astype(np.complex64).tolist(), False, 1, tags)
        chain = fe.channel_chain(plan)
        snk = blocks.vector_sink_c()
        tb.connect(src, chain, snk)
        tb.run()
        return np.array(snk.data()), snk.tags()

    def tag(self, offset, secs, frac):
        t = gr.tag_t()
        t.offset = offset
        t.key = pmt.intern("rx_time")
        t.value = pmt.make_tuple(pmt.from_uint64(secs), pmt.from_double(frac))
        return t

    def test_resampler_band_and_tags(self):
        plan = fe.RatePlan(200e6, 3.125e6, 2.5e6, 2.5e6)
        fs = plan.input_rate_hz
        n = 125000  # 40 ms
        k = np.arange(n)
        inband = np.exp(2j * np.pi * 0.7e6 * k / fs)
        # 1.5 MHz lies beyond the 1.375 MHz stop edge: it would alias to -1.0 MHz.
        outband = np.exp(2j * np.pi * 1.5e6 * k / fs)
        tags = [self.tag(0, 100, 0.0), self.tag(50000, 100, 0.016)]
        y, otags = self.run_chain(plan, inband + outband, tags)
        # The resampler's history costs the last ntaps / L outputs.
        self.assertLessEqual(n * 4 // 5 - len(y), len(plan.taps) // 4 + 1)
        # Steady state: past the filter's transient.
        ys = y[2000:-2000]
        ks = np.arange(ys.size) + 2000
        fo = 2.5e6
        amp_in = abs(np.mean(ys * np.exp(-2j * np.pi * 0.7e6 * ks / fo)))
        amp_alias = abs(np.mean(ys * np.exp(-2j * np.pi * (1.5e6 - fo) * ks / fo)))
        self.assertAlmostEqual(amp_in, 1.0, delta=0.01)
        self.assertLess(20 * np.log10(amp_alias), -55.0)
        rx = [t for t in otags if pmt.symbol_to_string(t.key) == "rx_time"]
        self.assertEqual([t.offset for t in rx], [0, 40000])
        self.assertAlmostEqual(pmt.to_double(pmt.tuple_ref(rx[1].value, 1)), 0.016)
        # 40000 output samples at 2.5 MS/s after the first tag: 16 ms, consistent.
        self.assertAlmostEqual(40000 / fo, 0.016)

    def test_narrower_channel_no_rate_change(self):
        plan = fe.RatePlan(200e6, 2.5e6, 2.5e6, 1.0e6)
        k = np.arange(50000)
        x = np.exp(2j * np.pi * 0.3e6 * k / 2.5e6) + np.exp(2j * np.pi * 0.8e6 * k / 2.5e6)
        y, otags = self.run_chain(plan, x, [self.tag(10, 5, 0.25)])
        ys = y[2000:-2000]
        ks = np.arange(ys.size) + 2000
        amp = [abs(np.mean(ys * np.exp(-2j * np.pi * f * ks / 2.5e6))) for f in (0.3e6, 0.8e6)]
        self.assertAlmostEqual(amp[0], 1.0, delta=0.01)
        self.assertLess(20 * np.log10(amp[1]), -55.0)
        self.assertEqual([t.offset for t in otags], [10])
        with self.assertRaises(ValueError):
            fe.channel_chain(fe.RatePlan(200e6, 2.5e6, 2.5e6, 2.5e6))


class FakeTime:
    def __init__(self, s):
        self.s = s

    def get_real_secs(self):
        return self.s


class FakeUsrp:
    """Records what align_device_time does; a PPS edge comes after 3 polls."""

    def __init__(self):
        self.calls = []
        self.polls = 0

    def set_time_now(self, t, mboard=0):
        self.calls.append(("now", t.get_real_secs()))

    def get_time_last_pps(self, mboard=0):
        self.polls += 1
        return FakeTime(7.0 if self.polls < 4 else 8.0)

    def set_time_next_pps(self, t):
        self.calls.append(("next_pps", t.get_real_secs()))

    def get_mboard_sensor(self, name, mboard=0):
        class V:
            def to_bool(self):
                return True

            def to_int(self):
                return 1700000000
        return V()


class TimeAlignTest(gr_unittest.TestCase):
    def test_internal(self):
        u = FakeUsrp()
        fe.align_device_time(u, "internal", sleep=lambda s: None)
        self.assertEqual(u.calls, [("now", 0.0)])

    def test_external_uses_host_second_at_next_pps(self):
        u = FakeUsrp()
        fe.align_device_time(u, "external", sleep=lambda s: None, host_time=lambda: 1234.02)
        self.assertEqual(u.calls, [("next_pps", 1235.0)])

    def test_gpsdo_uses_gps_second(self):
        u = FakeUsrp()
        fe.align_device_time(u, "gpsdo", sleep=lambda s: None, host_time=lambda: 5.0)
        self.assertEqual(u.calls, [("next_pps", 1700000001.0)])

    def test_no_pps(self):
        u = FakeUsrp()
        u.get_time_last_pps = lambda mboard=0: FakeTime(7.0)
        clock = iter(np.arange(0, 10, 0.5))
        with self.assertRaisesRegex(RuntimeError, "no PPS edge"):
            fe.align_device_time(u, "external", sleep=lambda s: None,
                                 host_time=lambda: next(clock))


class FakeSource(gr.sync_block):
    """Stands in for uhd.usrp_source: two channels, rx_time on sample 0, records calls."""

    def __init__(self, args, stream_args, num_samples=31250, device_time_s=0.3):
        gr.sync_block.__init__(self, "fake_usrp", None, [np.complex64, np.complex64])
        self.message_port_register_in(pmt.intern("command"))
        self.set_msg_handler(pmt.intern("command"), lambda m: None)
        self.args, self.calls, self.sent = args, [], 0
        self.num_samples, self.device_time_s = num_samples, device_time_s
        for name in ("set_subdev_spec", "set_clock_source", "set_time_source", "set_gain",
                     "set_antenna", "set_time_now", "set_start_time", "issue_stream_cmd"):
            setattr(self, name, self._recorder(name))
        self.rate = 0.0

    def _recorder(self, name):
        def f(*a):
            self.calls.append((name,) + a)
        return f

    def set_samp_rate(self, r):
        self.rate = r

    def get_samp_rate(self):
        return self.rate

    def set_center_freq(self, tune, ch):
        self.calls.append(("set_center_freq", ch))

    def get_center_freq(self, ch):
        return 1.85e9

    def get_gain(self, ch):
        return 20.0

    def get_antenna(self, ch):
        return "RX2"

    def get_time_now(self, mboard=0):
        return FakeTime(self.device_time_s)

    def work(self, input_items, output_items):
        if self.sent >= self.num_samples:
            return -1
        n = min(len(output_items[0]), self.num_samples - self.sent)
        k = np.arange(self.sent, self.sent + n)
        for ch in (0, 1):
            output_items[ch][:n] = np.exp(2j * np.pi * (0.2e6 + 0.1e6 * ch) * k / self.rate)
            if self.sent == 0:
                self.add_item_tag(ch, 0, pmt.intern("rx_time"),
                                  pmt.make_tuple(pmt.from_uint64(2), pmt.from_double(0.0)))
        self.sent += n
        return n


class FrontendWiringTest(gr_unittest.TestCase):
    """The whole block on a fake source: settings, timed start, outputs, tags."""

    def setUp(self):
        from gnuradio import uhd
        self.uhd, self.real = uhd, uhd.usrp_source
        self.made = []

        def make(args, stream_args, **kw):
            s = FakeSource(args, stream_args, device_time_s=self.device_time_s)
            self.made.append(s)
            return s
        uhd.usrp_source = make
        self.device_time_s = 0.3

    def tearDown(self):
        self.uhd.usrp_source = self.real

    def run_frontend(self, **kw):
        f = fe.usrp_frontend(device_args=LOOPBACK, **kw)
        tb = gr.top_block()
        sinks = [blocks.vector_sink_c(), blocks.vector_sink_c()]
        tb.connect((f, 0), sinks[0])
        tb.connect((f, 1), sinks[1])
        # The start guard is a message-only block: like any message source it
        # never finishes by itself (live streams never end), so stop the graph
        # once the fake source has delivered everything.
        tb.start()
        t0 = time.monotonic()
        while (len(sinks[1].data()) < 24900 and time.monotonic() - t0 < 10.0):
            time.sleep(0.02)
        tb.stop()
        tb.wait()
        return f, self.made[0], sinks

    def test_settings_and_outputs(self):
        f, src, sinks = self.run_frontend(gain_reference_db=11.0, gain_surveillance_db=22.0,
                                          antenna_surveillance="TX/RX")
        self.assertEqual(src.args, "type=x300,addr=127.0.0.1,master_clock_rate=2e+08")
        self.assertEqual(src.rate, 3.125e6)
        c = src.calls
        self.assertIn(("set_subdev_spec", "A:0 B:0", 0), c)
        self.assertIn(("set_gain", 11.0, 0), c)
        self.assertIn(("set_gain", 22.0, 1), c)
        self.assertIn(("set_antenna", "TX/RX", 1), c)
        self.assertIn(("set_center_freq", 0), c)
        self.assertIn(("set_center_freq", 1), c)
        starts = [x for x in c if x[0] == "set_start_time"]
        self.assertEqual(len(starts), 1)
        # Device time 0.3 s + 1 s delay -> the next whole second, 2 s.
        self.assertEqual(starts[0][1].get_real_secs(), 2.0)
        self.assertEqual(f.start_time_s, 2.0)
        self.assertFalse([x for x in c if x[0] == "issue_stream_cmd"])  # not late
        for ch, snk in enumerate(sinks):
            y = np.array(snk.data())
            self.assertGreater(len(y), 31250 * 4 // 5 - 50)
            tags = [t for t in snk.tags() if pmt.symbol_to_string(t.key) == "rx_time"]
            self.assertEqual([t.offset for t in tags], [0])
            f0 = (0.2e6 + 0.1e6 * ch)
            k = np.arange(1000, 20000)
            amp = abs(np.mean(y[k] * np.exp(-2j * np.pi * f0 * k / 2.5e6)))
            self.assertAlmostEqual(amp, 1.0, delta=0.01)

    def test_late_start_is_rearmed(self):
        self.device_time_s = 5.0  # the device clock passed the planned start
        f = fe.usrp_frontend(device_args=LOOPBACK)
        src = self.made[0]
        planned = f.start_time_s
        src.device_time_s = planned + 3.0
        warned = fe.log.count("late start")
        f.guard.start()
        time.sleep(0.5)
        self.assertEqual(fe.log.count("late start"), warned + 1)   # GR's logger warned
        cmds = [x for x in src.calls if x[0] == "issue_stream_cmd"]
        self.assertEqual(len(cmds), 1)
        self.assertGreaterEqual(cmds[0][1].time_spec.get_real_secs(), planned + 3.5)
        self.assertFalse(cmds[0][1].stream_now)


class NoDeviceTest(gr_unittest.TestCase):
    def test_no_device_names_args(self):
        t0 = time.monotonic()
        with self.assertRaises(RuntimeError) as cm:
            fe.usrp_frontend(device_args=LOOPBACK)
        dt = time.monotonic() - t0
        msg = str(cm.exception)
        print(f"no-device failure after {dt * 1e3:.0f} ms: {msg}")
        self.assertTrue(msg.startswith("no USRP answered at device args "
                                       "'type=x300,addr=127.0.0.1,master_clock_rate=2e+08'"), msg)
        self.assertNotIn("\n", msg)

    def test_bad_parameters_refused_before_uhd(self):
        cases = [
            (dict(input_rate_hz=3e6), "input_rate_hz"),
            (dict(clock_source="gps"), "clock_source"),
            (dict(time_source="pps"), "time_source"),
            (dict(gain_reference_db=-3.0), "gain_reference_db"),
            (dict(center_freq_hz=7e9), "center_freq_hz"),
            (dict(start_delay_s=0.0), "start_delay_s"),
            (dict(channel_bandwidth_hz=4e6), "channel_bandwidth_hz"),
            (dict(device_args="type=x300"), "addr="),
        ]
        for kw, word in cases:
            kw.setdefault("device_args", LOOPBACK)
            with self.assertRaises(ValueError, msg=str(kw)) as cm:
                fe.usrp_frontend(**kw)
            self.assertIn(word, str(cm.exception))


if __name__ == "__main__":
    unittest.main()
