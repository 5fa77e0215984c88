id: bistatic_sigmf_source
label: Bistatic SigMF Source
category: '[bistatic]'
flags: [python]

parameters:
- id: meta_path
  label: Recording (.sigmf-meta)
  dtype: file_open
  default: ''
- id: num_channels
  label: Channels (1 + M)
  dtype: int
  default: '5'
- id: length_multiple
  label: Length multiple
  dtype: int
  default: '1'
- id: repeat
  label: Repeat
  dtype: bool
  default: 'False'
  options: ['True', 'False']
- id: output_type
  label: Output type
  dtype: enum
  default: fc32
  options: [fc32, sc16]
  option_labels: [Complex float32, Complex int16]
  option_attributes:
    dtype: [complex, sc16]
  hide: part
- id: rx_time
  label: Time tag
  dtype: bool
  default: 'True'
  options: ['True', 'False']
  option_labels: [rx_time from core:datetime, none]
  hide: part

asserts:
- ${ num_channels >= 2 }
- ${ length_multiple >= 1 }

outputs:
- label: out
  domain: stream
  dtype: ${ output_type.dtype }
  multiplicity: ${ num_channels }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.sigmf_source(${meta_path}, repeat=${repeat}, expected_channels=${num_channels}, length_multiple=${length_multiple}, output_type='${output_type}', rx_time=${rx_time})

documentation: |-
  Plays a receiver's SigMF recording (NAME.sigmf-meta + NAME.sigmf-data).

  The recording: core:datatype cf32_le or ci16_le (ci16 scaled by 1/32768),
  core:sample_rate, core:num_channels = 1 + M interleaved, captures[0]
  core:frequency = carrier in Hz. Outputs: out0 the reference channel, out1..M the
  surveillance elements, streamed by the C++ Recording Source: complex float, or with
  Output type Complex int16 (ci16_le recordings only) the int16 samples as they are, for the
  Multi-CIT Canceller's int16 input (half the memory and traffic). Channels
  (1 + M) must equal the recording's core:num_channels (checked at construction).

  End of stream: the last item of every output carries the tag "eos" (PMT_T), then
  the block finishes. Set Length multiple to the CAF detector's hop in samples
  (hop_s * sample rate) so that the recording ends on a whole hop and the detector sees
  "eos" (its last message then tells offline trackers to finish) (Repeat = True loops forever,
  without "eos"). Time tag: the recording's captures[0] core:datetime, if any, becomes an
  rx_time tag on the first sample (as a USRP's device time), so that receivers are aligned by
  time. A later capture with another core:frequency (a retune) is refused; SigMF archives
  (.sigmf) are not read (extract them). The file is streamed, never read up front: NaN/Inf
  samples pass through (the detector flags their windows) and are counted as they are read,
  the first one's time logged once.
  Bad files (missing, malformed or incomplete metadata, other datatypes, data
  shorter than the metadata says) fail at construction with a one-line error that
  names the file.

file_format: 1
