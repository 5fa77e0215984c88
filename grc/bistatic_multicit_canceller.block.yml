id: bistatic_multicit_canceller
label: Multi-CIT Canceller
category: '[bistatic]'
flags: [ python, cpp ]

parameters:
- id: sample_rate_hz
  label: Sample rate (Hz)
  dtype: real
  default: samp_rate
- id: num_surveillance
  label: Surveillance elements (M)
  dtype: int
  default: '1'
  hide: part
- id: taps
  label: Taps K (delays 0..K-1 samples)
  dtype: int
  default: '16'
- id: cit_s
  label: Sub-CIT T_c (s)
  dtype: real
  default: '0.25'
- id: doppler_taps
  label: Doppler taps P (+-p/T_c)
  dtype: int
  default: '0'
  hide: part
- id: regularization
  label: Regularization (fraction of mean diagonal)
  dtype: real
  default: '1e-6'
  hide: part
- id: estimation_decimation
  label: Estimation decimation (blocks)
  dtype: int
  default: '8'
  hide: part
- id: lead_taps
  label: Lead taps A (advances 1..A samples)
  dtype: int
  default: '4'
  hide: part
- id: input_type
  label: Input type
  dtype: enum
  default: fc32
  options: [fc32, sc16]
  option_labels: [Complex float32, Complex int16]
  option_attributes:
    dtype: [complex, sc16]
  hide: part

inputs:
- label: ref
  domain: stream
  dtype: ${ input_type.dtype }
- label: surv
  domain: stream
  dtype: ${ input_type.dtype }
  multiplicity: ${ num_surveillance }

outputs:
- label: ref
  domain: stream
  dtype: complex
- label: clean
  domain: stream
  dtype: complex
  multiplicity: ${ num_surveillance }
- id: direct_path
  domain: message
  optional: true

asserts:
- ${ sample_rate_hz > 0 }
- ${ num_surveillance >= 1 }
- ${ taps >= 1 }
- ${ cit_s > 0 }
- ${ lead_taps >= 0 }
- ${ cit_s * sample_rate_hz >= 4 * (taps + lead_taps) }
- ${ doppler_taps >= 0 }
- ${ regularization >= 0 }
- ${ estimation_decimation >= 1 }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.multicit_canceller(${sample_rate_hz}, ${num_surveillance}, ${taps}, ${cit_s},
    ${doppler_taps}, ${regularization}, ${estimation_decimation}, ${lead_taps}, '${input_type}')
  callbacks:
  - set_regularization(${regularization})

cpp_templates:
  includes: ['#include <gnuradio/bistatic/multicit_canceller.h>']
  declarations: 'gr::bistatic::multicit_canceller::sptr ${id};'
  make: 'this->${id} = gr::bistatic::multicit_canceller::make(${sample_rate_hz}, ${num_surveillance},
    ${taps}, ${cit_s}, ${doppler_taps}, ${regularization}, ${estimation_decimation},
    ${lead_taps}, "${input_type}");'
  link: ['gnuradio::gnuradio-bistatic']
  callbacks:
  - set_regularization(${regularization})

documentation: |-
  Multi-CIT least-squares interference canceller: removes the direct path and static (zero-Doppler) clutter from the surveillance channels before the CAF detector (notch edge 0.34/T_c: 1.4 Hz at the default 0.25 s).

  Ports: in0 ref (reference channel) and in1..inM surveillance elements, complex float or int16 (sc16, read as value/32768); out0 the reference unchanged, out1..outM the cleaned surveillance, complex float. Items and stream tags stay aligned one-to-one; at end of stream every input item gets an output item. Message out direct_path: per sub-CIT, the direct-path coefficient of every element, for the array calibration (docs/calibration.md).

  Parameters, latency and bad input: include/gnuradio/bistatic/multicit_canceller.h; method, measured depth and the choice of defaults: docs/canceller.md.
file_format: 1
