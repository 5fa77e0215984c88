/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_ECHO_SYNTH_H
#define INCLUDED_BISTATIC_ECHO_SYNTH_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/gr_complex.h>
#include <complex>

namespace gr {
namespace bistatic {

/*!
 * \brief Per-sample synthesis of one scatterer's echo on every element of a ULA (the
 * simulator's inner loop, python/bistatic/scene.py ReceiverSynth; its numpy version there is
 * the reference).
 *
 * For sample i of a chunk (time t_i = t0_s + i / sample_rate_hz):
 *   b(i)   = sum_j taps[j] x[i + L - 1 - j] + dd(i) sum_j dtaps[j] x[i + L - 1 - j]
 *            (a windowed-sinc fractional delay and its first-order correction),
 *   dd(i)  = rel(i) dd_scale + dd_offset,
 *   s(i)   = b(i) exp(j rel(i)) c0 g_rot(t_i),
 *   out[m][i] += gain[m] s(i) exp(j m psi_scale cos(t_i)),
 * where rel (the echo's phase relative to c0, rad), cos (cosine of the echo's angle from the
 * array axis) and g_rot (the rotors' complex modulation) are linearly interpolated in time
 * from coarse grids, as numpy.interp does. Holds no Python state: the binding runs it without
 * the GIL.
 */
class BISTATIC_API echo_synth
{
public:
    /*!
     * \param num_taps L, the length of taps and dtaps; the input holds L - 1 samples of
     *        history before the chunk's first sample
     * \param num_elements M, the rows of the output (the surveillance elements)
     * \param sample_rate_hz the site's true sample rate (the echo's time axis)
     */
    echo_synth(int num_taps, int num_elements, double sample_rate_hz);

    /*!
     * \brief Adds the echo of n samples to out (M rows of n, row-major).
     *
     * \param x input, n + L - 1 samples (history first)
     * \param n samples in the chunk
     * \param taps the delay interpolator (L)
     * \param dtaps its first-order correction (L), or nullptr
     * \param t0_s time of the chunk's first sample
     * \param grid_t_s, rel_rad, cos_axis the geometry grid (num_grid increasing times; cos_axis
     *        may be nullptr when M = 1)
     * \param dd_scale, dd_offset dd(i) = rel(i) dd_scale + dd_offset (samples)
     * \param c0 the chunk's complex amplitude
     * \param rotor_t_s, rotor_gain the rotor modulation grid (num_rotor points; nullptr: none)
     * \param psi_scale element phase per unit cos (rad)
     * \param gain per-element complex gains (M), or nullptr (ideal)
     * \param out M x n, added to
     */
    void add(const gr_complex* x,
             int n,
             const gr_complex* taps,
             const gr_complex* dtaps,
             double t0_s,
             const double* grid_t_s,
             const double* rel_rad,
             const double* cos_axis,
             int num_grid,
             float dd_scale,
             float dd_offset,
             gr_complex c0,
             const double* rotor_t_s,
             const std::complex<double>* rotor_gain,
             int num_rotor,
             double psi_scale,
             const gr_complex* gain,
             gr_complex* out) const;

    int num_taps() const { return d_num_taps; }
    int num_elements() const { return d_num_elements; }
    double sample_rate_hz() const { return d_sample_rate_hz; }

private:
    int d_num_taps;
    int d_num_elements;
    double d_sample_rate_hz;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_ECHO_SYNTH_H */
