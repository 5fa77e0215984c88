id: bistatic_caf_detector
label: CAF Doppler Detector
category: '[bistatic]'
flags: [python, cpp]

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
- id: window_s
  label: CAF window (s)
  dtype: real
  default: '0.5'
- id: hop_s
  label: Hop (s)
  dtype: real
  default: '0.05'
- id: max_doppler_hz
  label: Max |Doppler| (Hz)
  dtype: real
  default: '200.0'
- id: delay_bins
  label: Delay bins (samples)
  dtype: int
  default: '4'
- id: gamma
  label: Threshold scale gamma
  dtype: real
  default: '2.6'
- id: cfar_cells
  label: Threshold cells P (each side)
  dtype: int
  default: '8'
  hide: part
- id: guard_cells
  label: Guard cells (each side)
  dtype: int
  default: '2'
  hide: part
- id: censor_cells
  label: Censored cells (largest neighbours)
  dtype: int
  default: '2'
  hide: part
- id: min_doppler_hz
  label: Notch, min |Doppler| (Hz)
  dtype: real
  default: '2.0'
- id: receiver
  label: Receiver name
  dtype: string
  default: rx1

inputs:
- label: ref
  domain: stream
  dtype: complex
- label: surv
  domain: stream
  dtype: complex
  multiplicity: ${ num_surveillance }

outputs:
- label: caf_db
  domain: stream
  dtype: float
  vlen: ${ 2*int(max_doppler_hz*window_s + 1e-9) + 1 }
- label: detections
  domain: message
  id: detections
  optional: true

asserts:
- ${ sample_rate_hz > 0 }
- ${ num_surveillance >= 1 }
- ${ hop_s > 0 and window_s >= hop_s }
- ${ abs(window_s / hop_s - round(window_s / hop_s)) < 1e-6 }
- ${ abs(hop_s * sample_rate_hz - round(hop_s * sample_rate_hz)) < 1e-6 * max(1, hop_s * sample_rate_hz) }
- ${ max_doppler_hz * window_s >= 1 }
- ${ 6 * max_doppler_hz <= sample_rate_hz }
- ${ delay_bins >= 1 }
- ${ cfar_cells >= 1 and 0 <= guard_cells < cfar_cells }
- ${ 0 <= censor_cells < 2 * (cfar_cells - guard_cells) }
- ${ 1 < gamma < 1 + 2 * (cfar_cells - guard_cells) - censor_cells }
- ${ 0 <= min_doppler_hz <= max_doppler_hz }

templates:
  imports: from gnuradio import bistatic
  make: bistatic.caf_detector(${sample_rate_hz}, ${num_surveillance}, ${window_s}, ${hop_s},
    ${max_doppler_hz}, ${delay_bins}, ${gamma}, ${cfar_cells}, ${guard_cells}, ${min_doppler_hz},
    ${receiver}, ${censor_cells})
  callbacks:
  - set_gamma(${gamma})
  - set_min_doppler_hz(${min_doppler_hz})

cpp_templates:
  includes: ['#include <gnuradio/bistatic/caf_detector.h>']
  declarations: 'gr::bistatic::caf_detector::sptr ${id};'
  make: 'this->${id} = gr::bistatic::caf_detector::make(${sample_rate_hz}, ${num_surveillance},
    ${window_s}, ${hop_s}, ${max_doppler_hz}, ${delay_bins}, ${gamma}, ${cfar_cells}, ${guard_cells},
    ${min_doppler_hz}, "${receiver}", ${censor_cells});'
  link: ['gnuradio::gnuradio-bistatic']
  callbacks:
  - set_gamma(${gamma})
  - set_min_doppler_hz(${min_doppler_hz})

documentation: |-
  Cross-ambiguity function (CAF) + adaptive-threshold (CFAR) bistatic Doppler detector: every hop, the CAF of each cleaned surveillance element against the reference over the last window, combined over the elements, thresholded per Doppler bin.

  Inputs: ref (reference channel), surv (M cleaned surveillance elements), gr_complex, aligned.
  Outputs: caf_db, a float vector of doppler_bins() = 2*floor(max_doppler_hz*window_s)+1 bins per hop (20 log10 of the detection statistic; -150 dB for invalid windows): feed a Qt time raster. Message "detections": one PMT dict per hop (python/bistatic/detection.py is its codec and lists the keys); after a stream tag "eos", one more dict flagged "eos".

  Parameters and behaviour (rx_time, gaps, bad samples): include/gnuradio/bistatic/caf_detector.h; design and measured false-alarm rates: docs/detector.md.
file_format: 1
