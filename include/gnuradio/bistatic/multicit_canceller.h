/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_MULTICIT_CANCELLER_H
#define INCLUDED_BISTATIC_MULTICIT_CANCELLER_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/block.h>
#include <string>

namespace gr {
namespace bistatic {

/*!
 * \brief Multi-CIT least-squares canceller of the direct path and static clutter.
 * \ingroup bistatic
 *
 * Inputs: in0 = reference, in1..inM = surveillance elements (gr_complex).
 * Outputs: out0 = the reference passed through unchanged, out1..outM = cleaned
 * surveillance. Output item n belongs to input item n on every port; tags are
 * copied one-to-one by absolute offset.
 *
 * The stream is cut into sub-CITs of cit_s seconds. For each, the surveillance is
 * projected by regularized least squares onto taps + lead_taps shifted copies of the
 * reference (delays -lead_taps..taps-1 samples: the surveillance may lead the reference by
 * a fraction of a sample or more, and fractional delays spread each path over +-4 samples),
 * optionally also onto copies shifted by +-p/cit_s Hz,
 * p = 1..doppler_taps, and the projection is subtracted. Each filter is estimated on
 * 2*cit_s centred on its sub-CIT and filters are interpolated between sub-CIT centres,
 * so there are no steps at the segment edges. Diagonal loading is
 * regularization * mean(diag(X^H X)) (scale invariant). Correlations are accumulated on
 * every estimation_decimation-th block of at most 1026 - 2*(taps+lead_taps) samples (986 with
 * the defaults; the correlations run on 1024-point FFTs up to 64 taps).
 *
 * Latency: the block holds up to 2*cit_s + lead_taps samples of input before an output is
 * final; at end of stream the remaining samples are flushed with the last filters (nothing
 * is lost; the reference after the end is taken as zeros for the last lead_taps items).
 * Windows with NaN/Inf samples are not used for estimation (the previous filter is
 * kept); non-finite surveillance samples stay non-finite at the same items only.
 *
 * Message output "direct_path": for every solved sub-CIT, the direct-path coefficient of
 * every surveillance element, for array calibration (python/bistatic/calibration.py,
 * docs/calibration.md). The direct path reaches element m with b_m = g_m a_m(theta_eNB) c
 * (g_m the element's complex gain, a_m the steering vector, c common to all elements).
 * b is the best rank-1 fit W ~ h b^T of the zero-Doppler filter weights (of a second solve
 * loaded by 1e-2 of the mean diagonal: bounded out-of-band noise) on lags k0-2..k0+2
 * around the dominant lag k0 (the argmax of the sum over elements of |w_m[k]|^2), in the
 * metric of the reference's correlation matrix, h scaled to 1 at k0. Why: one lag chosen for
 * the whole array cannot follow clutter on one element; the common profile h absorbs any
 * fractional delay (which spreads the path over neighbouring taps, identically on every
 * element), and the correlation metric ignores weight combinations outside the reference's
 * band, which only carry noise. Clutter more than ~3 samples from the direct path is
 * outside the window. Published when the sub-CIT's filter is solved (about 1.5*cit_s after
 * its centre); nothing is computed per sample (an M x M eigenproblem per sub-CIT).
 * The message is a PMT dict:
 * - "time_s" (double): centre of the sub-CIT, s from the block's first input item
 * - "offset" (uint64): the same as an absolute input item index (match it to rx_time tags)
 * - "lag_samples" (long): the dominant lag k0 (surveillance behind reference), samples;
 *   "delay_samples" (double): k0 refined by a parabola through the lag powers
 * - "coefficients" (c32vector, M): b_m
 * - "std_error" (f32vector, M): one-sigma complex standard error of b_m (from the residual
 *   power of element m and the correlation matrix)
 * - "misfit" (f32vector, M): fraction of element m's direct-path window power the common
 *   profile does not explain (clutter or multipath near the direct path's delay)
 * Sub-CITs whose window holds NaN/Inf (filter kept) publish nothing.
 */
class BISTATIC_API multicit_canceller : virtual public gr::block
{
public:
    typedef std::shared_ptr<multicit_canceller> sptr;

    /*!
     * \param sample_rate_hz        input sample rate, Hz (> 0)
     * \param num_surveillance      M surveillance elements (>= 1)
     * \param taps                  K delayed reference copies, delays 0..K-1 samples (>= 1)
     * \param cit_s                 sub-CIT T_c, s (> 0, at least 4*taps samples)
     * \param doppler_taps          P: extra copies shifted by +-p/T_c, p = 1..P (>= 0)
     * \param regularization        diagonal loading, fraction of the mean diagonal (>= 0)
     * \param estimation_decimation correlations on every d-th block (~1000 samples) (>= 1)
     * \param lead_taps             A: extra copies advanced by 1..A samples (>= 0); cit_s must
     *                              span at least 4*(taps+lead_taps) samples
     * \param input_type            "fc32" (complex float) or "sc16" (complex int16, I and Q
     *                              interleaved as UHD's sc16 and SigMF ci16_le, read as
     *                              value / 32768): half the memory for the look-ahead the
     *                              block keeps; the outputs are complex float either way
     *
     * Defaults (docs/canceller.md): K = 16 (6.4 us, 1.9 km excess path at 2.5 MS/s),
     * T_c = 0.25 s (notch edge 0.34/T_c = 1.4 Hz, inside the detector's 2 Hz exclusion; two
     * sub-CITs per 0.5 s CAF window), loading 1e-6 (bias below -90 dB), d = 8 (same depth as d = 1),
     * A = 4 (a band-limited fractional delay or a lead of a few samples is cancelled).
     */
    static sptr make(double sample_rate_hz,
                     int num_surveillance = 1,
                     int taps = 16,
                     double cit_s = 0.25,
                     int doppler_taps = 0,
                     double regularization = 1e-6,
                     int estimation_decimation = 8,
                     int lead_taps = 4,
                     const std::string& input_type = "fc32");

    virtual void set_regularization(double regularization) = 0;
    virtual double regularization() const = 0;
    virtual double sample_rate_hz() const = 0;
    virtual int num_surveillance() const = 0;
    virtual int taps() const = 0;
    virtual int lead_taps() const = 0;
    virtual double cit_s() const = 0;
    virtual int doppler_taps() const = 0;
    virtual int estimation_decimation() const = 0;
    //! "fc32" or "sc16"
    virtual std::string input_type() const = 0;
    //! sub-CIT length actually used, samples (even)
    virtual int segment_samples() const = 0;
    //! worst-case look-ahead before an output item is final, samples
    virtual int latency_samples() const = 0;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_MULTICIT_CANCELLER_H */
