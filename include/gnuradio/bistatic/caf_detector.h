/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_DETECTOR_H
#define INCLUDED_BISTATIC_CAF_DETECTOR_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/sync_decimator.h>
#include <string>

namespace gr {
namespace bistatic {

/*!
 * \brief CAF + adaptive-threshold (CFAR) bistatic Doppler detector.
 * \ingroup bistatic
 *
 * Inputs: in0 = reference, in1..inM = cleaned surveillance elements (gr_complex,
 * aligned sample for sample). Every hop (hop_s) it evaluates the cross-ambiguity
 * function R(f, tau) = mean over the last window_s of surv[n] conj(ref[n-tau])
 * exp(-j 2 pi f n Ts) (Hann taper), tau = 0..delay_bins-1, |f| <= max_doppler_hz,
 * reusing per-hop decimated partial products, and applies the paper's adaptive
 * threshold beta = gamma/(2P+1) sum_{p=-P..P} |R(f + p df)| (guard cells and
 * the |f| < min_doppler_hz notch excluded from the sum and from detection; the
 * censor_cells largest neighbours left out too, so that a strong echo nearby
 * does not mask a weaker one).
 *
 * Output 0: float vector of doppler_bins() = 2*floor(max_doppler_hz*window_s)+1,
 * bins 1/window_s apart centred on 0 Hz: 20 log10 of the detection statistic
 * max_tau sqrt(mean_m |R_m(f, tau)|^2), one vector per hop (decimation = hop
 * samples). Invalid windows (warm-up, gap, NaN/Inf, zeros, bursts) carry -150 dB.
 * Every vector carries an rx_time tag (tuple(uint64 secs, double frac)): the time
 * of its window centre, the detections' time_s.
 *
 * Message output "detections": one PMT dict per hop with exactly the keys of
 * python/bistatic/detection.py (its one codec, which lists them).
 *
 * Time: rx_time tags (tuple(uint64 secs, double frac)) when present, else
 * sample count / sample_rate_hz from the stream start; a tag disagreeing with
 * the extrapolated time by more than one sample marks a gap.
 * Bad input: a hop with NaN/Inf ("nonfinite"), an all-zero reference or element
 * ("zero"), or a power more than 40 dB above the running median of the last 16
 * hop powers ("burst") is excluded; the windows holding it or a gap are invalid
 * (no detections). A stream tag "eos" on the last item of a hop makes the block
 * send one more message flagged "eos" (valid False) after that hop's.
 */
class BISTATIC_API caf_detector : virtual public gr::sync_decimator
{
public:
    typedef std::shared_ptr<caf_detector> sptr;

    /*!
     * \param sample_rate_hz  input sample rate, Hz
     * \param num_surveillance M surveillance elements (inputs 1..M)
     * \param window_s        CAF window, s (an integer multiple of hop_s)
     * \param hop_s           hop between windows, s (hop_s*sample_rate_hz integer)
     * \param max_doppler_hz  Doppler span +-max_doppler_hz (<= sample_rate_hz/6)
     * \param delay_bins      delays 0..delay_bins-1 samples searched (max over delay)
     * \param gamma           threshold scale,
     *                        1 < gamma < 1 + 2*(cfar_cells - guard_cells) - censor_cells
     * \param cfar_cells      P: cells each side in the threshold sum
     * \param guard_cells     cells each side next to the cell left out of the sum
     * \param min_doppler_hz  |f| below this is not detected (canceller notch), Hz
     * \param receiver        receiver name put in every message
     * \param censor_cells    largest neighbour cells left out of the sum (0: the paper's)
     */
    static sptr make(double sample_rate_hz,
                     int num_surveillance = 1,
                     double window_s = 0.5,
                     double hop_s = 0.05,
                     double max_doppler_hz = 200.0,
                     int delay_bins = 4,
                     double gamma = 2.6,
                     int cfar_cells = 8,
                     int guard_cells = 2,
                     double min_doppler_hz = 2.0,
                     const std::string& receiver = "rx1",
                     int censor_cells = 2);

    virtual void set_gamma(double gamma) = 0;
    virtual double gamma() const = 0;
    virtual void set_min_doppler_hz(double min_doppler_hz) = 0;
    virtual double min_doppler_hz() const = 0;
    //! Length of the output vector: 2*floor(max_doppler_hz*window_s)+1.
    virtual int doppler_bins() const = 0;
    virtual double window_s() const = 0;
    virtual double hop_s() const = 0;
    virtual double max_doppler_hz() const = 0;
    virtual int delay_bins() const = 0;
    virtual int cfar_cells() const = 0;
    virtual int guard_cells() const = 0;
    virtual int censor_cells() const = 0;
    //! Rate of the decimated products the window FFT sees, Hz.
    virtual double decimated_rate_hz() const = 0;
    //! Decimation filter delay included in time_s, s.
    virtual double group_delay_s() const = 0;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_CAF_DETECTOR_H */
