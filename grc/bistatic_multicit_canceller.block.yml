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
  Multi-CIT least-squares interference canceller: removes the direct path and static
  (zero-Doppler) clutter from the surveillance channels before the CAF detector.

  Ports
    in0  ref   : reference channel (aimed at the base station), complex float or int16
    in1..inM   : surveillance elements, of the same type
    out0 ref   : the reference passed through unchanged (feed it to the CAF detector)
    out1..outM : cleaned surveillance
    direct_path (message): per sub-CIT, the direct-path coefficient of every element (dict:
      time_s, offset, coefficients, std_error, misfit, lag_samples ...), for the array
      calibration (bistatic.calibration, docs/calibration.md); layout in the header Doxygen
  Output item n belongs to input item n on every port; stream tags (rx_time ...) are
  copied one-to-one by absolute offset, so reference and cleaned channels stay aligned.

  Method
    The stream is cut into sub-CITs of T_c seconds. For each, the surveillance is projected
    by regularized least squares onto K + A shifted copies x[n-k] of the reference,
    k = -A..K-1 (A = lead taps: the surveillance may lead the reference; optionally also
    onto x[n-k] exp(+-j 2 pi p n / T_c), p = 1..P) and the projection is subtracted. Each filter is estimated on 2*T_c centred on its sub-CIT (half a sub-CIT over
    each edge) and the filters are interpolated between sub-CIT centres: no steps at the
    edges. Diagonal loading = regularization * mean(diag(X^H X)): scale invariant.
    Correlations are exact, by FFT; estimation_decimation d uses every d-th block of ~1000
    samples.

  Parameters
    Input type: Complex float32 or Complex int16 (sc16: I, Q interleaved int16 as a UHD
      source's sc16 output or a SigMF ci16_le file, read as value / 32768). int16 input
      halves the memory for the look-ahead the block holds and its traffic (replaying ci16
      recordings, two 4-element chains take 15 % less CPU: docs/canceller.md); the outputs
      are complex float either way.
    Sample rate (Hz): input rate.
    Surveillance elements M: number of surveillance inputs/outputs (>= 1).
    Taps K: delays 0..K-1 samples (K >= 1; 16 at 2.5 MS/s = 6.4 us = 1.9 km excess path).
    Sub-CIT T_c (s): > 0 and at least 4*(K+A) samples. Echoes in the tap span with
      |f_D| < ~0.34/T_c lose more than 3 dB (1.4 Hz at the default 0.25 s).
    Doppler taps P: >= 0; widens the notch to about (P + 0.34)/T_c, for moving clutter.
    Regularization: >= 0, fraction of the mean diagonal (default 1e-6; the loading bias
      limits the depth to ~80 dB at 1e-4, ~60 dB at 1e-3).
    Estimation decimation: >= 1 (default 8: residual still >35 dB below the noise, ~1.7x
      faster than 1).
    Lead taps A: >= 0 (default 4): reference copies advanced by 1..A samples. Fractional
      delays spread each path over about +-4 samples (band-limited interpolation) and
      cables/triggers can make the surveillance lead the reference; causal taps alone leave
      that energy (a 0.4-sample lead: output 27 dB above the noise; with A = 4: 0.25 dB).
      Adds A samples of latency; the last A outputs of a stream are cancelled with zeros for
      the reference after its end.

  Latency and end of stream
    An output item is final once 2*T_c + A samples of later input have arrived. The block
    keeps that look-ahead in its input buffers, not in a copy (GNU Radio history of
    ~2*T_c + 0.05 s: the upstream buffers grow to ~2x that, ~22 MB per channel at 2.5 MS/s
    and the defaults, 11 MB with int16 input). At end of stream the held samples are flushed
    with the last filters: every input item gets an output item. The stream ends with its shortest
    input (the others' surplus items are dropped).

  Bad input
    Windows containing NaN/Inf samples (or sums that overflow) are not used for estimation:
    the previous filter is kept and later windows are clean again. Non-finite surveillance
    samples stay non-finite at the same items only (the detector flags those windows);
    non-finite reference samples are zeroed for the filtering. An all-zero reference window
    keeps the previous filter (no division by zero). Finite huge bursts are not rejected:
    they can spoil the two filters whose windows contain them (up to ~2*T_c of output).

  Measured (docs/canceller.md, tests/bench/canceller_figures.py), defaults, 55 dB
  direct-to-noise: direct path + static clutter removed to ~90 dB (synthetic LTE-like OFDM)
  and ~90 dB (real LTE capture) below the direct path, i.e. the output is the noise floor;
  a surveillance leading the reference by 0.4 samples: 0.25 dB over the noise (27 dB with
  lead taps 0); Doppler notch edge (3 dB loss of an echo inside the taps) 0.34/T_c = 1.4 Hz;
  the kernel alone ~4.5 ns per sample single-threaded with M = 1, ~12-16 ns with M = 4
  (tests/bench/README.md).

file_format: 1
