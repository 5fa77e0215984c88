/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include <gnuradio/bistatic/echo_synth.h>
#include <algorithm>
#include <cmath>
#include <vector>
#include <stdexcept>
#include <string>

namespace gr {
namespace bistatic {

namespace {

// numpy.interp on an increasing grid, for increasing x: a cursor instead of a search
template <typename T>
class interp_cursor
{
public:
    interp_cursor(const double* xp, const T* fp, int n) : d_xp(xp), d_fp(fp), d_n(n) {}

    //! the segment of x: -1 before the grid, n - 1 from its last point on, else j with
    //! xp[j] <= x < xp[j + 1]
    int segment(double x)
    {
        if (x < d_xp[0])
            return -1;
        if (x >= d_xp[d_n - 1])
            return d_n - 1;
        if (d_j < 0)
            d_j = 0;
        while (x >= d_xp[d_j + 1])
            d_j++;
        return d_j;
    }

    //! the value at x in segment j, as numpy.interp computes it (the slope cached per segment)
    T value(int j, double x)
    {
        if (j < 0)
            return d_fp[0];
        if (j >= d_n - 1)
            return d_fp[d_n - 1];
        return slope(j) * (x - d_xp[j]) + d_fp[j];
    }

    //! the value's change per unit x in segment j
    T slope(int j)
    {
        if (j < 0 || j >= d_n - 1)
            return T(0);
        if (j != d_slope_j) {
            d_slope_j = j;
            d_slope = (d_fp[j + 1] - d_fp[j]) / (d_xp[j + 1] - d_xp[j]);
        }
        return d_slope;
    }

    T operator()(double x) { return value(segment(x), x); }

private:
    const double* d_xp;
    const T* d_fp;
    int d_n;
    int d_j = -1;
    int d_slope_j = -2;
    T d_slope = T(0);
};

// exp(j scale f(t)) of a linearly interpolated f at t_i = t0 + i dt, sample after sample: the
// phase is linear inside a grid segment, so the phasor turns by a fixed step there (double
// precision; exact again at every segment's first sample)
class phasor_track
{
public:
    phasor_track(const double* xp, const double* fp, int n, double scale, double dt)
        : d_f(xp, fp, n), d_scale(scale), d_dt(dt)
    {
    }

    std::complex<double> next(double t)
    {
        const int j = d_f.segment(t);
        if (j != d_j) {
            d_j = j;
            d_z = std::polar(1.0, d_scale * d_f.value(j, t));
            d_step = std::polar(1.0, d_scale * d_f.slope(j) * d_dt);
        } else {
            d_z *= d_step;
        }
        return d_z;
    }

private:
    interp_cursor<double> d_f;
    double d_scale, d_dt;
    int d_j = -2;
    std::complex<double> d_z, d_step;
};

// plain complex product (std::complex's operator* takes the slow NaN-checking path)
inline gr_complex mul(gr_complex a, gr_complex b)
{
    return { a.real() * b.real() - a.imag() * b.imag(),
             a.real() * b.imag() + a.imag() * b.real() };
}

inline gr_complex to_float(std::complex<double> z)
{
    return { static_cast<float>(z.real()), static_cast<float>(z.imag()) };
}

// the interpolator's output over a block: acc[i] = sum_j taps[j] x[i + L - 1 - j] (j_lo..j_hi,
// the taps that are not zero), split real
// and imaginary parts so that the inner loop vectorizes
void fir_block(const float* xr, const float* xi, int nb, const gr_complex* taps, int L,
               int j_lo, int j_hi, float* ar, float* ai)
{
    std::fill(ar, ar + nb, 0.0f);
    std::fill(ai, ai + nb, 0.0f);
    for (int j = j_lo; j <= j_hi; j++) {
        const float tr = taps[j].real(), ti = taps[j].imag();
        const float* pr = xr + (L - 1 - j);
        const float* pi = xi + (L - 1 - j);
#pragma omp simd
        for (int i = 0; i < nb; i++) {
            ar[i] += tr * pr[i] - ti * pi[i];
            ai[i] += tr * pi[i] + ti * pr[i];
        }
    }
}

constexpr int BLOCK = 512;

} // namespace

echo_synth::echo_synth(int num_taps, int num_elements, double sample_rate_hz)
    : d_num_taps(num_taps), d_num_elements(num_elements), d_sample_rate_hz(sample_rate_hz)
{
    if (num_taps < 1)
        throw std::invalid_argument("echo_synth: num_taps must be >= 1, got " +
                                    std::to_string(num_taps));
    if (num_elements < 1)
        throw std::invalid_argument("echo_synth: num_elements must be >= 1, got " +
                                    std::to_string(num_elements));
    if (!(sample_rate_hz > 0 && std::isfinite(sample_rate_hz)))
        throw std::invalid_argument("echo_synth: sample_rate_hz must be positive");
}

void echo_synth::add(const gr_complex* x,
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
                     gr_complex* out) const
{
    const int L = d_num_taps;
    const int M = d_num_elements;
    if (n <= 0)
        return;
    if (num_grid < 1)
        throw std::invalid_argument("echo_synth: empty geometry grid");
    if (M > 1 && !cos_axis)
        throw std::invalid_argument("echo_synth: an array needs the cos grid");
    const double dt = 1.0 / d_sample_rate_hz;
    interp_cursor<double> rel_at(grid_t_s, rel_rad, num_grid);
    phasor_track rel_phasor(grid_t_s, rel_rad, num_grid, 1.0, dt);
    phasor_track psi_phasor(grid_t_s, M > 1 ? cos_axis : rel_rad, num_grid, psi_scale, dt);
    const bool rotors = rotor_t_s && rotor_gain && num_rotor > 0;
    interp_cursor<std::complex<double>> rot_at(rotor_t_s, rotor_gain, rotors ? num_rotor : 1);

    // the interpolator is nonzero over ~2 _HALF taps of the L (L holds the longest delay of
    // the scene): only those are summed
    int j_lo = L, j_hi = -1;
    for (int j = 0; j < L; j++) {
        const bool nz = taps[j] != gr_complex(0) || (dtaps && dtaps[j] != gr_complex(0));
        if (nz) {
            j_lo = std::min(j_lo, j);
            j_hi = std::max(j_hi, j);
        }
    }
    std::vector<float> xr(BLOCK + L - 1), xi(BLOCK + L - 1);
    std::vector<float> a0r(BLOCK), a0i(BLOCK), a1r(BLOCK), a1i(BLOCK);
    for (int b0 = 0; b0 < n; b0 += BLOCK) {
        const int nb = std::min(BLOCK, n - b0);
        for (int k = 0; k < nb + L - 1; k++) {
            xr[k] = x[b0 + k].real();
            xi[k] = x[b0 + k].imag();
        }
        fir_block(xr.data(), xi.data(), nb, taps, L, j_lo, j_hi, a0r.data(), a0i.data());
        if (dtaps)
            fir_block(xr.data(), xi.data(), nb, dtaps, L, j_lo, j_hi, a1r.data(), a1i.data());
        for (int k = 0; k < nb; k++) {
            const int i = b0 + k;
            const double t = i * dt + t0_s;
            gr_complex s(a0r[k], a0i[k]);
            if (dtaps) {
                const float dd = static_cast<float>(rel_at(t)) * dd_scale + dd_offset;
                s += gr_complex(dd * a1r[k], dd * a1i[k]);
            }
            s = mul(mul(s, to_float(rel_phasor.next(t))), c0);
            if (rotors)
                s = mul(s, to_float(rot_at(t)));
            out[i] += gain ? mul(s, gain[0]) : s;
            if (M > 1) {
                const gr_complex w = to_float(psi_phasor.next(t));
                for (int m = 1; m < M; m++) {
                    s = mul(s, w);
                    out[static_cast<size_t>(m) * n + i] += gain ? mul(s, gain[m]) : s;
                }
            }
        }
    }
}

} // namespace bistatic
} // namespace gr
