/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_MULTICIT_KERNEL_H
#define INCLUDED_BISTATIC_MULTICIT_KERNEL_H

#include <gnuradio/bistatic/api.h>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace gr {
namespace bistatic {

/*!
 * Multi-CIT least-squares interference canceller (plain C++, no GNU Radio block types).
 *
 * The stream is cut into sub-CITs ("segments") of L = T_c * fs samples. The filter of
 * segment j is estimated on a window of 2L samples centred on the segment centre c_j (half a
 * segment over each edge) and the filters are interpolated linearly between consecutive
 * centres, so the applied filter never jumps at a segment boundary. Per filter:
 *   min_w |s - X w|^2 + mu |w|^2,  X = [x[n-k] e^{+j 2 pi p n / L}], k = -A..K-1, p = -P..P,
 *   mu = regularization * trace(X^H X) / ((K+A) (2P+1))   (scale invariant diagonal loading).
 * A = lead_taps: reference copies advanced by up to A samples, for a surveillance channel that
 * leads the reference (fractional delays, cable differences). Internally the reference is
 * handled as x'[n] = x[n+A] with causal lags 0..K+A-1, so outputs wait A more input samples;
 * at end of stream the unknown x[N..N+A-1] are zeros.
 *
 * Streaming use: push() input, pop() what available() says, finish() at end of stream (then
 * every pushed sample can be popped: nothing is lost). Output sample n belongs to input n.
 * The input stays in the caller's memory (see push()).
 */
class BISTATIC_API multicit_kernel
{
public:
    typedef std::complex<float> cfloat;
    typedef std::complex<int16_t> cshort; //!< sc16: read as value / 32768

    /*!
     * Direct-path coefficient of every surveillance element for one sub-CIT (the filter of
     * segment j). Model: the direct path reaches element m as b_m h[n - tau] (*) x, with h
     * the same delay profile for every element (the array is a few wavelengths across, far
     * below one sample) and b_m = g_m a_m(theta_eNB) c, g_m the element's complex gain.
     *
     * Estimation, from the p = 0 (zero-Doppler) lags of the filter W (lags x M) of a second
 * solve with the loading raised to 1e-2 of the mean diagonal (with a band-limited reference
 * the canceller's own weights carry noise amplified along lag combinations outside the band,
 * which a window of taps no longer cancels; the loading shrinks every element's filter by
 * the same operator, so the ratios between elements are kept):
     * - the dominant lag k0 maximises sum_m |w_m[k]|^2 (one lag for the whole array, so no
     *   element picks a clutter tap);
     * - on the window k0-2 .. k0+2 (a fractional delay spreads the path over these: at
     *   half a sample 90 % of its energy), the common profile h and the coefficients b are
     *   the best rank-1 fit W ~ h b^T in the metric of the reference's correlation matrix
     *   R (principal eigenvector of W^H R W). In that metric the fit weighs what the taps
     *   predict of the surveillance signal: lag combinations outside the reference's band
     *   (where the least squares weights are only noise) count for nothing, and a
     *   fractional delay costs nothing because h takes whatever shape it has. h is scaled
     *   to h[k0] = 1, so b_m is the weight of the dominant tap of the direct path.
     * Clutter at lags more than ~3 samples away from the direct path does not enter the
     * window; clutter within it, with another spatial signature, shows as misfit.
     */
    struct direct_path_estimate {
        int64_t segment;        //!< sub-CIT index j
        int64_t centre_sample;  //!< stream index of the sub-CIT's centre, (j + 1/2) L
        int lag_samples;        //!< dominant lag k0 (surveillance behind reference), samples
        double delay_samples;   //!< k0 refined by a parabola through the lag powers
        std::vector<cfloat> coefficients; //!< b_m, per element
        //! standard error of b_m (one sigma, complex: E|b - b_true|^2 = std_error^2) from
        //! the least-squares residual power of element m and R^-1
        std::vector<float> std_error;
        //! per element, fraction of the window's predicted power |X (w_m - h b_m)|^2 /
        //! |X w_m|^2 that the common profile does not explain (0 = a single direct path)
        std::vector<float> misfit;
    };

    multicit_kernel(double sample_rate_hz,
                    int num_surveillance,
                    int taps,
                    double cit_s,
                    int doppler_taps,
                    double regularization,
                    int estimation_decimation,
                    int lead_taps = 0); // the block's default is 4
    ~multicit_kernel();
    multicit_kernel(const multicit_kernel&) = delete;
    multicit_kernel& operator=(const multicit_kernel&) = delete;

    //! Samples in the caller's memory: sample i of the stream (absolute index from 0) is
    //! reference[i - first] and surveillance[m][i - first] for first <= i < first + count.
    //! Those past the ones given before are new; up to space() of them are taken (returned).
    //! The kernel reads its look-ahead there instead of keeping a copy, so the view must
    //! reach back history_samples() before the newest sample taken so far (first may be
    //! negative: those samples are never read) and stay where it is until the next push();
    //! pop() and finish() read it too. A GNU Radio input buffer with
    //! set_history(history_samples() + 1) is such a view (push it on every work call).
    size_t push(int64_t first,
                const cfloat* reference,
                const cfloat* const* surveillance,
                size_t count);
    //! the same for complex int16 input (half the memory for the look-ahead); a stream
    //! keeps the type of its first push()
    size_t push(int64_t first,
                const cshort* reference,
                const cshort* const* surveillance,
                size_t count);
    //! how far back push() must reach (samples before the newest one taken)
    size_t history_samples() const;
    //! how many new samples push() can take now
    size_t space() const;
    //! end of stream: make every pushed sample available (tail uses the last filters)
    void finish();
    //! number of output samples ready to pop
    size_t available() const;
    //! copy the n oldest ready outputs (reference passed through, M cleaned channels)
    void pop(cfloat* reference_out, cfloat* const* surveillance_out, size_t n);

    //! convenience for tests and scripts: whole arrays in, whole arrays out (calls finish())
    void process_all(const std::vector<cfloat>& reference,
                     const std::vector<std::vector<cfloat>>& surveillance,
                     std::vector<std::vector<cfloat>>& cleaned);

    void set_regularization(double regularization);
    double regularization() const { return d_regularization; }
    double sample_rate_hz() const { return d_fs; }
    int num_surveillance() const { return d_M; }
    int taps() const { return d_K; }
    int lead_taps() const { return d_A; }
    double cit_s() const { return d_cit_s; }
    int doppler_taps() const { return d_P; }
    int estimation_decimation() const { return d_decim; }
    //! segment length L in samples (even)
    int segment_samples() const { return 2 * d_H; }
    //! worst-case input look-ahead before an output sample is final (samples)
    int latency_samples() const { return 4 * d_H + d_A; }

    //! diagnostics: filters solved so far, windows skipped because of bad data
    uint64_t knots_solved() const { return d_knots_solved; }
    uint64_t knots_skipped() const { return d_knots_skipped; }
    //! weights of the most recent filter for channel m, index i + (K+A)*(p+P), i = 0..K+A-1
    //! being the weight of x[n + A - i] e^{j 2 pi p n / L} (lag i - A)
    std::vector<cfloat> last_weights(int m) const;
    //! direct-path estimates of the sub-CITs solved since the last call, oldest first (one
    //! per solved filter; windows skipped for bad data give none). Costs nothing per
    //! sample: an M x M eigenproblem per sub-CIT.
    std::vector<direct_path_estimate> take_direct_path_estimates();

private:
    template <typename T>
    size_t push_typed(int64_t first,
                      const T* reference,
                      const T* const* surveillance,
                      size_t count);
    void solve_knot(int64_t j);
    void estimate_complete_halves();
    struct impl;
    std::unique_ptr<impl> d;
    double d_fs, d_cit_s, d_regularization;
    int d_M, d_K, d_A, d_P, d_decim, d_H;
    uint64_t d_knots_solved = 0, d_knots_skipped = 0;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_MULTICIT_KERNEL_H */
