/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 *
 */
#include "pydoc_macros.h"
#define D(...) DOC(gr, bistatic, __VA_ARGS__)
/*
  Docstrings of the Python bindings, filled from the header's Doxygen by
  docs/doxygen/update_pydoc.py (see README.md): do not edit by hand.
 */


static const char* __doc_gr_bistatic_caf_detector = R"doc(CAF + adaptive-threshold (CFAR) bistatic Doppler detector.

Inputs: in0 = reference, in1..inM = cleaned surveillance elements (gr_complex, aligned sample for sample). Every hop (hop_s) it evaluates the cross-ambiguity function R(f, tau) = mean over the last window_s of surv[n] conj(ref[n-tau]) exp(-j 2 pi f n Ts) (Hann taper), tau = 0..delay_bins-1, |f| <= max_doppler_hz, reusing per-hop decimated partial products, and applies the paper's adaptive threshold beta = gamma/(2P+1) sum_{p=-P..P} |R(f + p df)| (guard cells and the |f| < min_doppler_hz notch excluded from the sum and from detection; the censor_cells largest neighbours left out too, so that a strong echo nearby does not mask a weaker one).


Output 0: float vector of doppler_bins() = 2*floor(max_doppler_hz*window_s)+1, bins 1/window_s apart centred on 0 Hz: 20 log10 of the detection statistic max_tau sqrt(mean_m |R_m(f, tau)|^2), one vector per hop (decimation = hop samples). Invalid windows (warm-up, gap, NaN/Inf, zeros, bursts) carry -150 dB. Every vector carries an rx_time tag (tuple(uint64 secs, double frac)): the time of its window centre, the detections' time_s.


Message output "detections": one PMT dict per hop with exactly the keys of python/bistatic/detection.py (its one codec, which lists them).


Time: rx_time tags (tuple(uint64 secs, double frac)) when present, else sample count / sample_rate_hz from the stream start; a tag disagreeing with the extrapolated time by more than one sample marks a gap. Bad input: a hop with NaN/Inf ("nonfinite"), an all-zero reference or element ("zero"), or a power more than 40 dB above the running median of the last 16 hop powers ("burst") is excluded; the windows holding it or a gap are invalid (no detections). A stream tag "eos" on the last item of a hop makes the block send one more message flagged "eos" (valid False) after that hop's.

Constructor Specific Documentation:



Args:
    sample_rate_hz : input sample rate, Hz
    num_surveillance : M surveillance elements (inputs 1..M)
    window_s : CAF window, s (an integer multiple of hop_s)
    hop_s : hop between windows, s (hop_s*sample_rate_hz integer)
    max_doppler_hz : Doppler span +-max_doppler_hz (<= sample_rate_hz/6)
    delay_bins : delays 0..delay_bins-1 samples searched (max over delay)
    gamma : threshold scale, 1 < gamma < 1 + 2*(cfar_cells - guard_cells) - censor_cells
    cfar_cells : P: cells each side in the threshold sum
    guard_cells : cells each side next to the cell left out of the sum
    min_doppler_hz : |f| below this is not detected (canceller notch), Hz
    receiver : receiver name put in every message
    censor_cells : largest neighbour cells left out of the sum (0: the paper's))doc";


static const char* __doc_gr_bistatic_caf_detector_caf_detector = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_make = R"doc(CAF + adaptive-threshold (CFAR) bistatic Doppler detector.

Inputs: in0 = reference, in1..inM = cleaned surveillance elements (gr_complex, aligned sample for sample). Every hop (hop_s) it evaluates the cross-ambiguity function R(f, tau) = mean over the last window_s of surv[n] conj(ref[n-tau]) exp(-j 2 pi f n Ts) (Hann taper), tau = 0..delay_bins-1, |f| <= max_doppler_hz, reusing per-hop decimated partial products, and applies the paper's adaptive threshold beta = gamma/(2P+1) sum_{p=-P..P} |R(f + p df)| (guard cells and the |f| < min_doppler_hz notch excluded from the sum and from detection; the censor_cells largest neighbours left out too, so that a strong echo nearby does not mask a weaker one).


Output 0: float vector of doppler_bins() = 2*floor(max_doppler_hz*window_s)+1, bins 1/window_s apart centred on 0 Hz: 20 log10 of the detection statistic max_tau sqrt(mean_m |R_m(f, tau)|^2), one vector per hop (decimation = hop samples). Invalid windows (warm-up, gap, NaN/Inf, zeros, bursts) carry -150 dB. Every vector carries an rx_time tag (tuple(uint64 secs, double frac)): the time of its window centre, the detections' time_s.


Message output "detections": one PMT dict per hop with exactly the keys of python/bistatic/detection.py (its one codec, which lists them).


Time: rx_time tags (tuple(uint64 secs, double frac)) when present, else sample count / sample_rate_hz from the stream start; a tag disagreeing with the extrapolated time by more than one sample marks a gap. Bad input: a hop with NaN/Inf ("nonfinite"), an all-zero reference or element ("zero"), or a power more than 40 dB above the running median of the last 16 hop powers ("burst") is excluded; the windows holding it or a gap are invalid (no detections). A stream tag "eos" on the last item of a hop makes the block send one more message flagged "eos" (valid False) after that hop's.

Constructor Specific Documentation:



Args:
    sample_rate_hz : input sample rate, Hz
    num_surveillance : M surveillance elements (inputs 1..M)
    window_s : CAF window, s (an integer multiple of hop_s)
    hop_s : hop between windows, s (hop_s*sample_rate_hz integer)
    max_doppler_hz : Doppler span +-max_doppler_hz (<= sample_rate_hz/6)
    delay_bins : delays 0..delay_bins-1 samples searched (max over delay)
    gamma : threshold scale, 1 < gamma < 1 + 2*(cfar_cells - guard_cells) - censor_cells
    cfar_cells : P: cells each side in the threshold sum
    guard_cells : cells each side next to the cell left out of the sum
    min_doppler_hz : |f| below this is not detected (canceller notch), Hz
    receiver : receiver name put in every message
    censor_cells : largest neighbour cells left out of the sum (0: the paper's))doc";


static const char* __doc_gr_bistatic_caf_detector_set_gamma = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_gamma = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_set_min_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_min_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_doppler_bins = R"doc(Length of the output vector: 2*floor(max_doppler_hz*window_s)+1.)doc";


static const char* __doc_gr_bistatic_caf_detector_decimated_rate_hz = R"doc(Rate of the decimated products the window FFT sees, Hz.)doc";


static const char* __doc_gr_bistatic_caf_detector_group_delay_s = R"doc(Decimation filter delay included in time_s, s.)doc";


static const char* __doc_gr_bistatic_caf_detector_window_s = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_hop_s = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_max_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_delay_bins = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_cfar_cells = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_guard_cells = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_censor_cells = R"doc()doc";
