id: bistatic_recording_source
label: Bistatic Recording Source (raw interleaved)
category: '[bistatic]'
flags: [python, cpp]

parameters:
- id: data_path
  label: Data file
  dtype: file_open
  default: ''
- id: num_channels
  label: Channels
  dtype: int
  default: '5'
- id: ci16
  label: Sample type
  dtype: bool
  default: 'True'
  options: ['True', 'False']
  option_labels: [ci16_le, cf32_le]
- id: num_samples
  label: Samples (per channel)
  dtype: int
  default: '2500000'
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
- id: sample_rate_hz
  label: Sample rate (for the log)
  dtype: real
  default: '0'
  hide: part

asserts:
- ${ num_channels >= 1 }
- ${ num_samples >= 1 }
- ${ ci16 or output_type == 'fc32' }

outputs:
- label: out
  domain: stream
  dtype: ${ output_type.dtype }
  multiplicity: ${ num_channels }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.recording_source(${data_path}, ${num_channels}, ${ci16}, ${num_samples}, ${repeat}, '${output_type}', ${sample_rate_hz})

cpp_templates:
  includes: ['#include <gnuradio/bistatic/recording_source.h>']
  declarations: 'gr::bistatic::recording_source::sptr ${id};'
  make: 'this->${id} = gr::bistatic::recording_source::make("${data_path}", ${num_channels}, ${ci16}, ${num_samples}, ${repeat}, "${output_type}", ${sample_rate_hz});'
  link: ['gnuradio::gnuradio-bistatic']

documentation: |-
  Streams the data file of a multi-channel recording: num_samples frames of num_channels
  interleaved complex samples, cf32_le or ci16_le (scaled by 1/32768). Output c is channel c,
  complex float; with Output type Complex int16 (ci16_le files only) the int16 samples as they
  are, for the Multi-CIT Canceller's int16 input.

  This is the sample path of the Bistatic SigMF Source, which reads and checks the SigMF
  metadata and should normally be used instead; this block takes the layout as parameters
  (for raw files from other recorders).

  Without Repeat the last item of every output carries the tag "eos" (PMT_T) and the block
  finishes (the CAF detector then closes its message stream); with Repeat the file loops.
  A file shorter than num_samples frames, or one that cannot be opened, fails at construction
  with a one-line error naming the file. cf32 NaN/Inf samples pass through and are counted as
  they are read; the first one is logged once, with its time when the sample rate is set.

file_format: 1
