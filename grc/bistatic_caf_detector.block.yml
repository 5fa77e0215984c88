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
  Cross-ambiguity function (CAF) + adaptive-threshold bistatic Doppler detector.

  Every hop it evaluates, over the last window,
    R_m(f, tau) = sum_n w[n] surv_m[n] conj(ref[n - tau]) exp(-j 2 pi f n Ts) / sum_n w[n]
  (Hann taper w, tau = 0 .. delay_bins-1 samples, |f| <= max_doppler_hz), reusing the
  decimated products of every hop (the windows overlap window_s/hop_s times). The
  products are low-passed and decimated once per sample (CIC-2 then a Kaiser FIR;
  measured alias rejection >= 99.7 dB for tones anywhere up to fs/2, 125-137 dB at +-800 Hz),
  so rotor lines and LTE frame lines outside the span never fold into it.
  Scale: an echo a * ref * exp(j 2 pi f_D t) gives |R(f_D)| = |a| * mean|ref|^2.

  Detection statistic: A(f) = max over tau of sqrt(mean over elements |R_m(f, tau)|^2)
  (non-coherent over the M elements; = |R| for M = 1), on bins 1/window_s apart.
  A bin f is detected when A(f) >= beta(f) = gamma/N * sum over S of A(f + p df),
  S = {0} plus {guard < |p| <= P} (the cell itself is in the sum, as in the paper;
  with guard = 0 this is gamma/(2P+1) sum_{p=-P..P}), restricted to the span and outside
  the notch, N = |S|; and A(f) is a local maximum; the two end bins are never
  detections; |f| < min_doppler_hz (the canceller's notch) is neither detected nor
  summed. Beyond the paper, the censor_cells largest neighbours are left out of the
  sum and of N (0 = the paper's rule): a walker's or a car's strong echo a few bins
  away then no longer lifts beta over the drone's. Since the cell is in its own sum,
  gamma < 1 + 2(P - guard) - censor_cells.
  Doppler is refined on a 2x zero-padded grid by a parabola through log |R|
  (bias < 0.002 bin = 0.004 Hz with the Hann taper).
  Noise-only false alarms per bin (measured, censor 0): gamma 2.0: 1.3e-3,
  2.5: 2e-5 (0.4 % of hops), 2.8 and above: none in 2.3e5 cells; the default censor 2
  with gamma 2.6 gives the same rate as censor 0 with 2.5. See docs/detector.md.

  Inputs
    ref: reference channel (gr_complex).
    surv: M cleaned surveillance elements (gr_complex), aligned with ref.

  Outputs
    caf_db: float vector, vlen = 2*floor(max_doppler_hz*window_s)+1, bin i at
      (i - floor(max_doppler_hz*window_s)) / window_s Hz, 20 log10 A(f); one vector per
      hop (the block decimates by hop_s*sample_rate_hz). Invalid windows (warm-up,
      gap, non-finite, zero, burst) are all -150 dB. Feed a Qt time raster sink for
      the time-Doppler picture.
    detections (message): one PMT dict per hop (decode with
      gnuradio.bistatic.detection.from_pmt):
        receiver             symbol     the receiver parameter
        time_s               double     centre of the window (filter delay included), s:
                                        rx_time based when tags are present, else
                                        sample count / sample_rate_hz
        hop_index            uint64     hops since the stream start
        valid                bool       False: warm-up (first window_s/hop_s - 1 hops),
                                        or the window holds a gap / bad hop
        flags                symbol     comma separated: gap, nonfinite, zero, burst, warmup;
                                        "eos" alone: end of the recording (see below)
        doppler_hz           f64vector  refined Doppler of each detection, Hz
        magnitude            f64vector  refined peak A (linear)
        threshold            f64vector  beta at the detection bin
        snr_db               f64vector  magnitude^2 over the median A^2 of the span (notch
                                        excluded), dB
        delay_samples        s32vector  delay bin of each detection
        baseline_doppler_hz  double     highest A in the span outside the notch (refined);
                                        NaN if invalid
        baseline_magnitude   double     its A (0 if invalid)
        num_elements         uint64     M
        snapshots            c32vector  per detection, the complex R_m of every element at the
                                        detection cell (its delay, nearest 2x-grid bin):
                                        row-major [detection][M]
      Invalid windows carry empty vectors.

  Time and bad input
    rx_time tags (tuple(uint64 secs, double frac), as UHD emits) set the time base; a tag
    that disagrees with the extrapolated time by more than one sample is a gap: the
    windows spanning it are flagged "gap" and the time base restarts from the tag.
    A hop with NaN/Inf ("nonfinite"), an all-zero reference or element ("zero"), or a
    power more than 40 dB above the running median of the last 16 hop powers ("burst")
    is excluded (its products zeroed, filters restarted); the windows containing it are
    invalid with no detections; later windows are clean.
    End of a recording: a stream tag "eos" on the last item of a hop makes the detector send
    one more dict with flags "eos" (valid False, no detections) after that hop's, so that
    offline trackers know every hop has arrived.

  Parameters
    sample_rate_hz: input rate, Hz.  num_surveillance: M >= 1.
    window_s: CAF window, s (integer multiple of hop_s; resolution 1/window_s Hz).
    hop_s: s between outputs; hop_s*sample_rate_hz must be an integer.
    max_doppler_hz: span +-Hz; <= sample_rate_hz/6.
    delay_bins: delays 0..delay_bins-1 samples searched (max over delay).
    gamma: threshold scale, 1 < gamma < 1 + 2(P - guard). Default 2.5.
    cfar_cells (P): cells each side in the threshold. Default 8.
    guard_cells: cells each side next to the cell left out (the Hann main lobe). Default 2.
    min_doppler_hz: notch, Hz: match the canceller's notch. Default 4.
    receiver: name put in every message.
file_format: 1
