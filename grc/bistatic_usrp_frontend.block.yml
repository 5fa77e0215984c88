id: bistatic_usrp_frontend
label: USRP-2953R Front End (bistatic)
category: '[bistatic]'
flags: [python, throttle]

parameters:
-   id: device_args
    label: Device args
    dtype: string
    default: type=x300,addr=192.168.40.2
-   id: center_freq_hz
    label: Center freq (Hz)
    dtype: real
    default: 1.85e9
-   id: input_rate_hz
    label: Device rate (S/s)
    dtype: real
    default: 3.125e6
    options: [3.125e6, 2.5e6, 5e6, 6.25e6]
    option_labels: [3.125 MS/s (200M/64), 2.5 MS/s (200M/80), 5 MS/s (200M/40), 6.25 MS/s (200M/32)]
-   id: output_rate_hz
    label: Output rate (S/s)
    dtype: real
    default: 2.5e6
-   id: channel_bandwidth_hz
    label: Channel bandwidth (Hz)
    dtype: real
    default: 2.5e6
-   id: gain_reference_db
    label: Reference gain (dB)
    dtype: real
    default: 20.0
-   id: gain_surveillance_db
    label: Surveillance gain (dB)
    dtype: real
    default: 30.0
-   id: antenna_reference
    label: Reference antenna
    dtype: string
    default: RX2
    options: [RX2, TX/RX]
-   id: antenna_surveillance
    label: Surveillance antenna
    dtype: string
    default: RX2
    options: [RX2, TX/RX]
-   id: clock_source
    label: Clock source
    dtype: string
    default: internal
    options: [internal, external, gpsdo]
    option_labels: [Internal, External, GPSDO]
-   id: time_source
    label: Time source
    dtype: string
    default: internal
    options: [internal, external, gpsdo]
    option_labels: [Internal, External, GPSDO]
-   id: start_delay_s
    label: Start delay (s)
    dtype: real
    default: 1.0
-   id: lo_offset_hz
    label: LO offset (Hz)
    dtype: real
    default: 0.0
    hide: part

outputs:
-   label: reference
    domain: stream
    dtype: complex
-   label: surveillance
    domain: stream
    dtype: complex

asserts:
- ${ 'addr=' in device_args or 'resource=' in device_args or 'serial=' in device_args }
- ${ 10e6 <= center_freq_hz <= 6e9 }
- ${ input_rate_hz > 0 and abs(200e6 / input_rate_hz - round(200e6 / input_rate_hz)) < 1e-6 or 'master_clock_rate' in device_args }
- ${ 0 < output_rate_hz <= input_rate_hz }
- ${ 0 < channel_bandwidth_hz <= output_rate_hz }
- ${ 0 <= gain_reference_db <= 76 }
- ${ 0 <= gain_surveillance_db <= 76 }
- ${ 0.2 <= start_delay_s <= 60 }
- ${ clock_source in ('internal', 'external', 'gpsdo') }
- ${ time_source in ('internal', 'external', 'gpsdo') }
- ${ abs(lo_offset_hz) <= 50e6 }

templates:
    imports: from gnuradio import bistatic
    make: |-
        bistatic.usrp_frontend(device_args=${device_args}, center_freq_hz=${center_freq_hz},
            input_rate_hz=${input_rate_hz}, output_rate_hz=${output_rate_hz},
            gain_reference_db=${gain_reference_db}, gain_surveillance_db=${gain_surveillance_db},
            antenna_reference=${antenna_reference}, antenna_surveillance=${antenna_surveillance},
            clock_source=${clock_source}, time_source=${time_source},
            channel_bandwidth_hz=${channel_bandwidth_hz}, start_delay_s=${start_delay_s},
            lo_offset_hz=${lo_offset_hz})
    callbacks:
    - set_gain_reference_db(${gain_reference_db})
    - set_gain_surveillance_db(${gain_surveillance_db})

documentation: |-
    Live front end for one receiver node: an NI USRP-2953R (UHD X310 family, type=x300)
    with two phase-coherent channels of one device.

    Outputs (gr_complex, at output_rate_hz):
      reference     channel 0 = daughterboard slot A (subdev A:0), the antenna aimed at the eNB
      surveillance  channel 1 = slot B (subdev B:0), the antenna/array aimed at the area
    Stream tags from the UHD source pass through: rx_time (device time of the sample, a
    tuple (uint64 full seconds, double fractional seconds)), rx_rate, rx_freq, on the first
    sample and after every overflow. The CAF detector uses rx_time for its time_s.

    2953R specifics:
      - master clock 200 MHz (set as master_clock_rate=200e6 in the device args unless given;
        184.32 MHz is the other choice). The FPGA DDC decimates it by an integer N, so the
        device rate must be 200 MHz / N: 2.5 MS/s (N=80), 3.125 MS/s (N=64), 5 MS/s (N=40) ...
        Even N use the DDC's half-band filters; odd N only the CIC (edge droop).
      - default: 3.125 MS/s from the device, then a FIR channel filter and a 4/5 rational
        resampler to exactly 2.5 MS/s. At 3.125 MS/s the 2.5 MHz slice lies in the flat part
        of the DDC's last half-band; taking 2.5 MS/s directly would let the DDC roll off and
        alias the slice's edges. Device rate = output rate is accepted (filter only if the
        channel bandwidth is narrower).
      - RF range 1.2..6 GHz, 160 MHz analog bandwidth per channel; gains outside the
        board's range are clipped by UHD, and the applied values are logged.
      - GPSDO on board: clock_source/time_source = gpsdo gives GPS-disciplined 10 MHz and
        GPS seconds at the PPS, which is how two receivers share one time base.

    Parameters:
      device_args: UHD device args; must name the device (addr=<IP> for 1/10 GbE,
        resource=RIO0 for PCIe): no broadcast discovery is done.
      center_freq_hz: carrier of the eNB downlink (Hz); the same on both channels.
      input_rate_hz: device (DDC) rate, S/s, 200 MHz / integer.
      output_rate_hz: rate of the outputs, S/s; input * L / M.
      channel_bandwidth_hz: channel filter width (Hz) between its -6 dB points, transition
        band 10 % of it, 70 dB stop band.
      gain_reference_db, gain_surveillance_db: RF gain per channel (dB); adjustable at run time.
      antenna_reference, antenna_surveillance: RX2 or TX/RX port of each channel.
      clock_source: internal | external (10 MHz input) | gpsdo; a flowgraph parameter or
        variable passes through (the live graph's -c/--clock-source).
      time_source: internal (device time set to 0) | external (PPS input; the host's UTC
        second is loaded at the next PPS) | gpsdo (GPS second loaded at the next PPS).
      start_delay_s: both channels start on one timed stream command at the first whole
        second of device time at least this long after construction; the flowgraph must
        start before then (if it starts late, the block re-arms the start and warns).
      lo_offset_hz: LO offset (Hz) to move the LO leakage out of the channel; 0 = none.

    With no device at device_args, construction fails with
    RuntimeError: no USRP answered at device args '<args>': <UHD's message>.
    The outputs feed the multicit_canceller (reference, surveillance) and then the CAF detector,
    as in the replay flowgraph. See docs/live.md.

file_format: 1
