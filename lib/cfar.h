/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CFAR_H
#define INCLUDED_BISTATIC_CFAR_H

#include <gnuradio/bistatic/api.h>
#include <vector>

namespace gr {
namespace bistatic {

struct cfar_detection {
    int bin = 0;              //!< coarse bin index 0..2K (f = (bin - K) * bin_hz)
    double doppler_hz = 0.0;  //!< refined
    double magnitude = 0.0;   //!< refined peak |R| (linear)
    double threshold = 0.0;   //!< beta at the coarse bin
    double snr_db = 0.0;      //!< magnitude^2 over the median |R|^2 of the span
    int fine_index = 0;       //!< fine-grid index of the peak (for snapshots)
};

/*!
 * \brief The paper's adaptive threshold on a magnitude spectrum. Plain C++.
 *
 * Bins k = 0..2K on the 1/window_s grid, f_k = (k - K) * bin_hz. Bin k is a
 * detection when
 *   |R_k| >= beta_k = gamma / N_k * sum_{p in S_k} |R_{k+p}|,
 *   S_k = {0} U {p : guard < |p| <= P},
 * restricted to bins inside the span and outside the notch, N_k = |S_k|, and
 * |R_k| > |R_{k-1}|, |R_k| >= |R_{k+1}| (local maximum; the two end bins of the
 * span are never detections). With guard = 0 and all cells available this is
 * exactly the paper's beta = gamma/(2P+1) sum_{p=-P..P} |R(f + p df)|: the cell
 * itself is in the sum, so a detection needs gamma < N_k and, for a lone cell,
 * |R_k| >= gamma/(N_k - gamma) * (sum of the others).
 * Bins with |f| < min_doppler_hz (the canceller's notch) are neither detected
 * nor used in sums, and a detection whose refined frequency falls inside the
 * notch (the skirt of a lobe inside it) is dropped: no reported frequency, the
 * baseline's included, has |f| < min_doppler_hz. censor > 0 (beyond the paper): the `censor` largest
 * neighbour cells are left out of the sum and of N_k, so that a stronger echo
 * (a walker, a car) a few bins away does not lift beta over the drone's echo.
 *
 * Refinement: on a fine grid `oversample` times denser (fine[j], j = oversample*k
 * at coarse bin k), the largest fine sample within +-(oversample-1) of the
 * coarse bin, then a parabola through the log magnitudes of it and its two
 * neighbours (see docs/detector.md for the bias with the Hann taper).
 */
class BISTATIC_API cfar
{
public:
    cfar(int half_bins,
         double bin_hz,
         int oversample,
         double gamma,
         int cells,
         int guard,
         double min_doppler_hz,
         int censor = 0);

    void set_gamma(double gamma);
    void set_min_doppler_hz(double min_doppler_hz);
    double gamma() const { return d_gamma; }
    double min_doppler_hz() const { return d_min_doppler_hz; }
    int cells() const { return d_cells; }
    int guard() const { return d_guard; }
    int censor() const { return d_censor; }
    int num_bins() const { return 2 * d_half_bins + 1; }
    double bin_doppler_hz(int k) const { return (k - d_half_bins) * d_bin_hz; }
    bool in_notch(int k) const;
    bool in_notch_hz(double doppler_hz) const;

    //! beta_k for coarse bin k
    double threshold(const float* coarse, int k) const;

    /*!
     * coarse: 2K+1 magnitudes. fine: per coarse bin, the fine spectrum
     * (2*oversample*K + 1 magnitudes) its refinement uses (e.g. that of its
     * best delay); nullptr entries or an empty vector: refine on the coarse grid.
     * Fills the detection set and the baseline (highest bin outside the notch
     * whose refined peak is outside it too); returns false if there is none.
     */
    bool detect(const float* coarse,
                const std::vector<const float*>& fine,
                std::vector<cfar_detection>& detections,
                cfar_detection& baseline) const;

    //! Fractional-index log-parabola peak of x[j-1], x[j], x[j+1] (clamped
    //! at the ends); returns the offset in [-0.5, 0.5], peak magnitude in *peak.
    static double parabolic_log(const float* x, int n, int j, double* peak);

private:
    void refine(const float* coarse,
                const float* fine,
                int k,
                cfar_detection& d) const;

    int d_half_bins;
    double d_bin_hz;
    int d_oversample;
    double d_gamma;
    int d_cells;
    int d_guard;
    int d_censor;
    double d_min_doppler_hz;
    mutable std::vector<float> d_neighbours; // scratch of threshold()
};

} // namespace bistatic
} // namespace gr

#endif
