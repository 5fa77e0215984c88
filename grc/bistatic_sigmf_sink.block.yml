id: bistatic_sigmf_sink
label: Bistatic SigMF Sink
category: '[bistatic]'
flags: [python]

parameters:
- id: path
  label: Recording path (NAME)
  dtype: file_save
  default: rx1
- id: sample_rate_hz
  label: Sample rate (Hz)
  dtype: float
  default: samp_rate
- id: carrier_hz
  label: Carrier (Hz)
  dtype: float
  default: 1.85e9
- id: num_channels
  label: Channels (1 + M)
  dtype: int
  default: '5'
- id: datatype
  label: Datatype
  dtype: string
  default: ci16_le
  options: [ci16_le, cf32_le]
  option_labels: [ci16_le (complex int16), cf32_le (complex float32)]

asserts:
- ${ sample_rate_hz > 0 }
- ${ carrier_hz > 0 }
- ${ num_channels >= 1 }

inputs:
- label: in
  domain: stream
  dtype: complex
  multiplicity: ${ num_channels }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.sigmf_sink(${path}, ${sample_rate_hz}, ${carrier_hz}, ${num_channels}, ${datatype})

documentation: |-
  Records 1 + M complex streams as one SigMF recording NAME.sigmf-meta +
  NAME.sigmf-data (in0 the reference, in1..M the surveillance elements, samples
  interleaved per channel).

  Datatype ci16_le stores round(value * 32768), clipped to int16 (keep peaks below
  1.0; a warning counts clipped values); cf32_le stores the floats. The metadata
  (validated against the SigMF schema) is written when the block is created, without
  a length, and completed with the length (an annotation core:sample_count) when the
  "eos" tag arrives (or by close()); until then readers use the data file's size.
  Parameters: path (NAME, or NAME.sigmf-meta/-data), sample rate in Hz, carrier in Hz
  (captures[0] core:frequency), number of channels, datatype.

file_format: 1
