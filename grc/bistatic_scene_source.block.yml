id: bistatic_scene_source
label: Bistatic Scene Source
category: '[bistatic]'
flags: [python]

parameters:
- id: scene
  label: Scene (preset)
  dtype: string
  default: u-shape
  options: [u-shape, triangle]
  option_labels: [U-shape, Triangle]
- id: receiver_index
  label: Receiver index
  dtype: int
  default: '0'
- id: sample_rate_hz
  label: Sample rate (Hz)
  dtype: float
  default: samp_rate
- id: seed
  label: Seed
  dtype: int
  default: '1'
- id: duration_s
  label: Duration (s, 0 = endless)
  dtype: raw
  default: None
- id: elements
  label: Surveillance elements M
  dtype: int
  default: '4'
- id: extra_movers
  label: Extra movers
  dtype: bool
  default: 'False'
  options: ['True', 'False']
- id: illuminator
  label: Illuminator
  dtype: string
  default: synthetic
- id: output_scale
  label: Output scale
  dtype: float
  default: '1.0'
- id: period_s
  label: Repeat period (s, None = never)
  dtype: raw
  default: None

asserts:
- ${ receiver_index >= 0 and receiver_index <= 1 }
- ${ sample_rate_hz > 0 }
- ${ elements >= 1 }
- ${ output_scale > 0 }
- ${ duration_s is None or duration_s >= 0 }
- ${ period_s is None or period_s > 0 }
- ${ illuminator == 'synthetic' or illuminator.startswith('capture:') }

outputs:
- label: ref
  domain: stream
  dtype: complex
- label: surv
  domain: stream
  dtype: complex
  multiplicity: ${ elements }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.scene_source(${scene}, ${receiver_index}, ${sample_rate_hz}, ${seed}, duration_s=${duration_s}, elements=${elements}, extra_movers=${extra_movers}, illuminator=${illuminator}, output_scale=${output_scale}, period_s=${period_s})

documentation: |-
  Simulated receiver of the paper's scene (one receiver of a two-receiver preset).

  Illuminator: an LTE-like FDD downlink (15 kHz OFDM, normal CP, cell-specific
  reference signals, PSS/SSS every 5 ms, traffic load varying per subframe, 12 RB
  in the 2.5 MHz slice) or a real capture ("capture:/path/file.bin").
  Reference channel: direct path (55 dB above the noise) + small multipath + noise.
  Surveillance element m: direct-path leakage (52 dB, the array phase of the base
  station's direction), static clutter (0.4-1.5 us, 15-35 dB), the drone echo with
  the exact bistatic delay and phase along the trajectory (Doppler = geometry D v),
  amplitude from the bistatic radar equation (RCS 0.01 m^2: about -15 to -25 dB per
  sample), 4 rotors of sinusoidal micro-Doppler (+-800 Hz, -15 dB each), optional
  walker and car, independent unit-power noise per channel. A carrier offset
  (|f| < 250 Hz, from the seed) is common to all channels of the receiver.

  Outputs: out0 the reference, out1..M the surveillance elements (gr_complex), noise
  power 1 per channel times Output scale. With a finite duration the last item of
  every output carries the tag "eos" (PMT_T) and the block then finishes.
  Streams chunk by chunk: memory stays flat for any duration.

  Parameters: Scene (preset u-shape or triangle; rx1 at (0,0) with its eNB at
  (-140,145) m, 1.85 GHz; rx2 at (40,0) with its eNB at (190,160) m, 1.87 GHz; ULA on
  the x axis, spacing lambda/2); Receiver index 0 or 1; Sample rate in Hz (any
  multiple of 100 Hz, default 2.5 MHz); Seed; Duration in s (None = the trajectory,
  0 = endless); M elements; Extra movers; Illuminator; Output scale (linear); Repeat
  period (None; or the illuminator, static paths and noise repeat with it, computed once:
  a fifth to a third less CPU, the same scene to windows shorter than the period).

file_format: 1
