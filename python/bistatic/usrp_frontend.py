# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""Live front end: one NI USRP-2953R (UHD X310 family, ``type=x300``) per receiver.

Two phase-coherent channels of one device: out0 = reference (daughterboard
slot A, ``A:0``: the antenna aimed at the eNB), out1 = surveillance (``B:0``).
The 200 MHz master clock feeds the FPGA's DDC, which decimates by an integer:
the host rate is 200 MHz / N. We take N = 64 (3.125 MS/s) by default and
resample by 4/5 to the 2.5 MS/s the chain runs at, through our own FIR channel
filter, because

* at 3.125 MS/s the 2.5 MHz slice sits inside the flat part of the DDC's last
  half-band filter, whereas at 200 MHz / 80 = 2.5 MS/s the DDC itself would
  roll off and alias the outer edges of the slice we keep;
* our filter then defines the channel edge (``channel_bandwidth_hz``, -6 dB
  points) with a known response, identical on both channels and at both
  receivers.

``input_rate_hz = output_rate_hz`` (e.g. 2.5e6 = 200 MHz / 80) is accepted too:
the DDC alone then sets the band, and the filter runs only when
``channel_bandwidth_hz`` is narrower than the rate.

Timing: the UHD source tags ``rx_time`` (and ``rx_rate``, ``rx_freq``) on the
first sample and after every overflow; the FIR decimator / rational resampler
propagate tags with their relative rate, so a tag keeps the device time of the
sample it lands on to within one input sample, minus the filter's group delay
(``group_delay_s``, the same on both channels and both receivers). Both
channels start on one timed stream command (``set_start_time``), so they are
sample-aligned; the start is put on a whole second of the device time so that
two receivers whose times are set from the same PPS sample on one grid.
"""

from fractions import Fraction
import math
import threading
import time

from gnuradio import gr
import pmt

from . import grlog

# GR's logger "usrp_frontend" (the rate planner and the device setup log before a block exists)
log = grlog.BlockLog("usrp_frontend")

MASTER_CLOCK_HZ = 200e6          # the 2953R's default master clock (184.32 MHz is the other)
SOURCES = ("internal", "external", "gpsdo")
SUBDEV_SPEC = "A:0 B:0"          # reference on A:0, surveillance on B:0
_MAX_RESAMPLE_TERM = 1000        # L and M of the rational resampler


def parse_device_args(device_args):
    """'k=v,k=v' -> ordered dict (values as strings)."""
    out = {}
    for item in str(device_args).split(","):
        item = item.strip()
        if not item:
            continue
        k, _, v = item.partition("=")
        out[k.strip()] = v.strip()
    return out


def full_device_args(device_args):
    """The device args handed to UHD: ``type=x300`` and ``master_clock_rate=200e6``
    added unless given. Refuses args that name no device: UHD would then
    broadcast a discovery on every interface."""
    d = parse_device_args(device_args)
    if not any(k in d and d[k] for k in ("addr", "resource", "serial", "addr0")):
        raise ValueError(
            f"device_args {device_args!r}: name the USRP with addr=<IP> (Ethernet) or "
            "resource=RIO0 (PCIe); discovery by broadcast is not done")
    d.setdefault("type", "x300")
    d.setdefault("master_clock_rate", "%g" % MASTER_CLOCK_HZ)
    return ",".join(f"{k}={v}" if v != "" else k for k, v in d.items())


def master_clock_hz(device_args):
    d = parse_device_args(device_args)
    try:
        return float(d.get("master_clock_rate", MASTER_CLOCK_HZ))
    except ValueError:
        raise ValueError(f"device_args: master_clock_rate={d['master_clock_rate']!r} "
                         "is not a number") from None


class RatePlan:
    """DDC decimation, resampling ratio and channel filter for one front end.

    ddc_decimation N (master clock / input rate), interpolation L and decimation
    M (output = input * L / M), taps (real, at input*L Hz, gain L), and the
    filter's group delay in seconds. taps is empty when no filter is needed.
    """

    def __init__(self, master_clock_hz, input_rate_hz, output_rate_hz, channel_bandwidth_hz,
                 transition_fraction=0.1, attenuation_db=70.0):
        for name, v in (("input_rate_hz", input_rate_hz), ("output_rate_hz", output_rate_hz),
                        ("channel_bandwidth_hz", channel_bandwidth_hz),
                        ("master clock", master_clock_hz)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        n = master_clock_hz / input_rate_hz
        if n < 1 or abs(n - round(n)) > 1e-6 * n:
            raise ValueError(
                f"input_rate_hz={input_rate_hz:g}: the DDC decimates the "
                f"{master_clock_hz / 1e6:g} MHz master clock by an integer, so the rate must "
                f"be {master_clock_hz / 1e6:g} MHz / N (e.g. /64 = "
                f"{master_clock_hz / 64 / 1e6:g} MS/s, /80 = {master_clock_hz / 80 / 1e6:g} MS/s)")
        self.master_clock_hz = float(master_clock_hz)
        self.ddc_decimation = int(round(n))
        self.input_rate_hz = self.master_clock_hz / self.ddc_decimation
        if self.ddc_decimation > 1 and self.ddc_decimation % 2:
            log.warning("input_rate_hz=%g: odd DDC decimation %d bypasses the half-band "
                        "filters (CIC droop at the band edges)", input_rate_hz, self.ddc_decimation)
        ratio = Fraction(output_rate_hz / self.input_rate_hz).limit_denominator(_MAX_RESAMPLE_TERM)
        if (ratio.numerator > _MAX_RESAMPLE_TERM or
                abs(float(ratio) * self.input_rate_hz - output_rate_hz) > 1e-9 * output_rate_hz):
            raise ValueError(
                f"output_rate_hz={output_rate_hz:g}: not a ratio L/M (L, M <= "
                f"{_MAX_RESAMPLE_TERM}) of the input rate {self.input_rate_hz:g}")
        if ratio > 1:
            raise ValueError(f"output_rate_hz={output_rate_hz:g} exceeds input_rate_hz="
                             f"{self.input_rate_hz:g}: the front end only decimates")
        self.interpolation = ratio.numerator
        self.decimation = ratio.denominator
        self.output_rate_hz = self.input_rate_hz * ratio.numerator / ratio.denominator
        if channel_bandwidth_hz > self.output_rate_hz * (1 + 1e-9):
            raise ValueError(
                f"channel_bandwidth_hz={channel_bandwidth_hz:g} exceeds output_rate_hz="
                f"{self.output_rate_hz:g}: a complex stream holds at most its rate")
        self.channel_bandwidth_hz = float(channel_bandwidth_hz)
        self.filter_rate_hz = self.input_rate_hz * self.interpolation
        needs_filter = (ratio != 1) or channel_bandwidth_hz < self.output_rate_hz * 0.999
        if needs_filter:
            from gnuradio.fft import window
            from gnuradio.filter import firdes
            # -6 dB at the channel edge, transition of a tenth of the bandwidth
            # centred on it: with the default 2.5 MHz at 2.5 MS/s, aliasing only
            # reaches the outer 5 % on each side, attenuated by >= 6 dB, and the
            # aliased energy is the same eNB's signal in both channels.
            self.taps = tuple(firdes.low_pass_2(
                self.interpolation, self.filter_rate_hz, channel_bandwidth_hz / 2,
                transition_fraction * channel_bandwidth_hz, attenuation_db,
                window.WIN_KAISER))
        else:
            self.taps = ()
        self.group_delay_s = (len(self.taps) - 1) / 2 / self.filter_rate_hz if self.taps else 0.0

    def __repr__(self):
        return (f"RatePlan({self.master_clock_hz / 1e6:g} MHz / {self.ddc_decimation} = "
                f"{self.input_rate_hz:g} S/s, x{self.interpolation}/{self.decimation} -> "
                f"{self.output_rate_hz:g} S/s, {len(self.taps)} taps, "
                f"group delay {self.group_delay_s * 1e6:.2f} us)")


class channel_chain(gr.hier_block2):
    """Channel filter + rate change of one complex stream (tags propagate)."""

    def __init__(self, plan):
        gr.hier_block2.__init__(self, "bistatic_channel_chain",
                                gr.io_signature(1, 1, gr.sizeof_gr_complex),
                                gr.io_signature(1, 1, gr.sizeof_gr_complex))
        from gnuradio import filter as grfilter
        if not plan.taps:
            raise ValueError(f"{plan}: no channel filter needed; connect the stream directly")
        self.plan = plan
        if plan.interpolation == 1:
            self.filter = grfilter.fir_filter_ccf(plan.decimation, list(plan.taps))
        else:
            self.filter = grfilter.rational_resampler_ccf(
                plan.interpolation, plan.decimation, list(plan.taps))
        self.connect(self, self.filter, self)


def _one_line(msg):
    return " ".join(str(msg).split())


def align_device_time(usrp, time_source, sleep=time.sleep, host_time=time.time,
                      timeout_s=1.5):
    """Set the device time so that two receivers share it (duck-typed usrp).

    internal: device time := 0 now (one device; its two channels share it).
    external: device time := the host's UTC second at the next PPS edge (host
        clocks NTP-synced to better than 0.5 s then agree on the second).
    gpsdo: device time := the GPS second at the next PPS edge.
    Returns the time source actually used.
    """
    from gnuradio import uhd
    if time_source == "internal":
        usrp.set_time_now(uhd.time_spec(0.0), 0)
        return time_source
    if time_source == "gpsdo" and _sensor_bool(usrp, "gps_locked") is False:
        log.warning("GPSDO not locked: the device time will not be GPS time until it is")
    # Wait for a PPS edge, then load the time that the following edge will carry.
    last = usrp.get_time_last_pps(0).get_real_secs()
    t0 = host_time()
    while usrp.get_time_last_pps(0).get_real_secs() == last:
        if host_time() - t0 > timeout_s:
            raise RuntimeError(f"time_source={time_source}: no PPS edge seen in {timeout_s:g} s; "
                               "check the PPS input (or the GPSDO)")
        sleep(0.01)
    # Just after the edge: the host clock (NTP) rounds to the second that began.
    secs = _gps_seconds(usrp) if time_source == "gpsdo" else round(host_time())
    usrp.set_time_next_pps(uhd.time_spec(float(secs + 1)))
    sleep(1.05)  # past the edge that loads it
    return time_source


def _sensor_bool(usrp, name):
    try:
        return bool(usrp.get_mboard_sensor(name, 0).to_bool())
    except Exception:  # sensor absent on this board
        return None


def _gps_seconds(usrp):
    try:
        return int(usrp.get_mboard_sensor("gps_time", 0).to_int())
    except Exception as e:
        raise RuntimeError(f"time_source=gpsdo: cannot read the GPSDO time: {_one_line(e)}") from None


def whole_second_start(now_s, start_delay_s):
    """The first whole second at least start_delay_s after now_s."""
    return float(math.ceil(now_s + start_delay_s))


def start_was_late(planned_start_s, device_now_at_start_s, margin_s=0.05):
    """True when the flowgraph started too late for the timed stream command."""
    return device_now_at_start_s > planned_start_s - margin_s


class _start_guard(gr.basic_block):
    """Re-arms the timed start when the flowgraph starts after the planned time.

    A stream command in the past makes UHD report a late command and stream
    nothing; this block's start() runs with the other blocks' and, in that
    case, issues a new timed start a little later (both channels still align).
    Message-only; its output is wired to the source's command port so that it
    belongs to the flowgraph (it never publishes).
    """

    def __init__(self, frontend):
        gr.basic_block.__init__(self, "bistatic_usrp_start_guard", None, None)
        self.message_port_register_out(pmt.intern("command"))
        self._frontend = frontend

    def start(self):
        fe = self._frontend
        try:
            now = fe.usrp.get_time_now(0).get_real_secs()
        except Exception:
            return True
        if start_was_late(fe.start_time_s, now):
            threading.Thread(target=fe._rearm, args=(now,), daemon=True).start()
        return True


class usrp_frontend(gr.hier_block2):
    """NI USRP-2953R front end: two aligned channels at output_rate_hz with rx_time tags.

    Outputs: out0 reference (A:0), out1 surveillance (B:0), gr_complex.
    Raises ValueError for bad parameters, RuntimeError("no USRP answered at
    device args '...': ...") when no device answers.
    """

    def __init__(self, device_args="type=x300,addr=192.168.40.2", center_freq_hz=1.85e9,
                 input_rate_hz=3.125e6, output_rate_hz=2.5e6, gain_reference_db=20.0,
                 gain_surveillance_db=30.0, antenna_reference="RX2", antenna_surveillance="RX2",
                 clock_source="internal", time_source="internal", channel_bandwidth_hz=2.5e6,
                 start_delay_s=1.0, lo_offset_hz=0.0):
        gr.hier_block2.__init__(self, "bistatic_usrp_frontend",
                                gr.io_signature(0, 0, 0),
                                gr.io_signature(2, 2, gr.sizeof_gr_complex))
        # Everything is checked before the device is touched.
        args = full_device_args(device_args)
        self.device_args = args
        if not (math.isfinite(center_freq_hz) and 10e6 <= center_freq_hz <= 6e9):
            raise ValueError(f"center_freq_hz={center_freq_hz!r}: outside 10 MHz..6 GHz "
                             "(the 2953R tunes 1.2..6 GHz)")
        for name, g in (("gain_reference_db", gain_reference_db),
                        ("gain_surveillance_db", gain_surveillance_db)):
            if not (math.isfinite(g) and 0.0 <= g <= 76.0):
                raise ValueError(f"{name}={g!r}: must be in 0..76 dB (UHD clips to the board's range)")
        for name, s in (("clock_source", clock_source), ("time_source", time_source)):
            if s not in SOURCES:
                raise ValueError(f"{name}={s!r}: must be one of {', '.join(SOURCES)}")
        if not (math.isfinite(start_delay_s) and 0.2 <= start_delay_s <= 60.0):
            raise ValueError(f"start_delay_s={start_delay_s!r}: must be 0.2..60 s "
                             "(time for the stream command to reach the device)")
        if not (math.isfinite(lo_offset_hz) and abs(lo_offset_hz) <= 50e6):
            raise ValueError(f"lo_offset_hz={lo_offset_hz!r}: must be within +-50 MHz")
        self.plan = RatePlan(master_clock_hz(args), float(input_rate_hz), float(output_rate_hz),
                             float(channel_bandwidth_hz))

        from gnuradio import uhd
        try:
            self.usrp = uhd.usrp_source(
                args, uhd.stream_args(cpu_format="fc32", otw_format="sc16", channels=[0, 1]))
        except Exception as e:  # UHD raises RuntimeError/LookupError wrapped as RuntimeError
            raise RuntimeError(f"no USRP answered at device args '{args}': {_one_line(e)}") from None

        u = self.usrp
        u.set_subdev_spec(SUBDEV_SPEC, 0)
        u.set_clock_source(clock_source, 0)
        u.set_time_source(time_source, 0)
        if clock_source != "internal" and _sensor_bool(u, "ref_locked") is False:
            log.warning("clock_source=%s: reference not locked", clock_source)
        u.set_samp_rate(self.plan.input_rate_hz)
        got = u.get_samp_rate()
        if abs(got - self.plan.input_rate_hz) > 1e-6 * self.plan.input_rate_hz:
            raise RuntimeError(f"input_rate_hz={self.plan.input_rate_hz:g}: the device runs at "
                               f"{got:g} S/s instead (master clock {self.plan.master_clock_hz:g})")
        for ch, gain, ant in ((0, gain_reference_db, antenna_reference),
                              (1, gain_surveillance_db, antenna_surveillance)):
            u.set_center_freq(uhd.tune_request(center_freq_hz, lo_offset_hz), ch)
            u.set_gain(gain, ch)
            u.set_antenna(ant, ch)
        log.info("usrp_frontend %s: %s, %s", args, self.plan,
                 ", ".join(f"ch{c} {u.get_center_freq(c) / 1e6:.6f} MHz "
                           f"{u.get_gain(c):.1f} dB {u.get_antenna(c)}" for c in (0, 1)))
        self.time_source = align_device_time(u, time_source)
        self.start_delay_s = float(start_delay_s)
        self.start_time_s = whole_second_start(u.get_time_now(0).get_real_secs(), start_delay_s)
        u.set_start_time(uhd.time_spec(self.start_time_s))

        if self.plan.taps:
            self.reference_chain = channel_chain(self.plan)
            self.surveillance_chain = channel_chain(self.plan)
            self.connect((u, 0), self.reference_chain, (self, 0))
            self.connect((u, 1), self.surveillance_chain, (self, 1))
        else:  # the DDC alone sets the band
            self.connect((u, 0), (self, 0))
            self.connect((u, 1), (self, 1))
        self.guard = _start_guard(self)
        self.msg_connect(self.guard, "command", u, "command")

    def _rearm(self, late_now_s):
        from gnuradio import uhd
        time.sleep(0.2)  # let the source's own start() create its streamer first
        now = self.usrp.get_time_now(0).get_real_secs()
        start = whole_second_start(now, 0.5)
        log.warning("flowgraph started at device time %.3f s, after the planned "
                    "start %.3f s; re-armed the timed start at %.3f s (raise start_delay_s)",
                    late_now_s, self.start_time_s, start, key="late start")
        cmd = uhd.stream_cmd(uhd.STREAM_MODE_START_CONTINUOUS)
        cmd.stream_now = False
        cmd.time_spec = uhd.time_spec(start)
        self.start_time_s = start
        self.usrp.issue_stream_cmd(cmd)

    # Runtime setters (GRC callbacks).
    def set_gain_reference_db(self, gain_db):
        self.usrp.set_gain(float(gain_db), 0)

    def set_gain_surveillance_db(self, gain_db):
        self.usrp.set_gain(float(gain_db), 1)

    @property
    def output_rate_hz(self):
        return self.plan.output_rate_hz

    @property
    def group_delay_s(self):
        return self.plan.group_delay_s
