/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Known-answer tests of the simulator's echo kernel: each case has a closed form (a tone of
// known Doppler, a ramp delayed by whole and fractional samples, element phases m psi cos).

#include <gnuradio/bistatic/echo_synth.h>
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <vector>

using namespace gr::bistatic;
using cd = std::complex<double>;

namespace {
constexpr double fs = 1000.0;

void check_close(gr_complex got, cd want, double tol)
{
    BOOST_CHECK_SMALL(std::abs(cd(got) - want), tol);
}
} // namespace

BOOST_AUTO_TEST_CASE(doppler_tone_from_a_linear_phase)
{
    // rel(t) = 2 pi f t on a two-point grid, input 1, a one-tap "delay": a tone of f Hz
    const int L = 3, n = 500;
    const double f = 37.0;
    echo_synth k(L, 1, fs);
    std::vector<gr_complex> x(n + L - 1, gr_complex(1, 0)), taps(L, 0), out(n, 0);
    taps[0] = 1;
    const double gt[2] = { 0.0, 1.0 }, rel[2] = { 0.0, 2 * M_PI * f };
    const gr_complex c0(0, 0.5);
    k.add(x.data(), n, taps.data(), nullptr, 0.0, gt, rel, nullptr, 2, 0, 0, c0, nullptr,
          nullptr, 0, 0.0, nullptr, out.data());
    for (int i = 0; i < n; i += 7)
        check_close(out[i], cd(0, 0.5) * std::polar(1.0, 2 * M_PI * f * i / fs), 2e-5);
}

BOOST_AUTO_TEST_CASE(whole_and_fractional_delay_of_a_ramp)
{
    // x[k] = k; taps pick x[i + L - 2] (one sample of delay), dtaps the forward difference
    // (1 on the ramp): out = (i + L - 2) + dd with dd = rel dd_scale + dd_offset = 0.25
    const int L = 4, n = 64;
    echo_synth k(L, 1, fs);
    std::vector<gr_complex> x(n + L - 1), taps(L, 0), dtaps(L, 0), out(n, gr_complex(10, 0));
    for (int i = 0; i < n + L - 1; i++)
        x[i] = gr_complex(i, 0);
    taps[1] = 1;
    dtaps[0] = 1;
    dtaps[1] = -1;
    const double gt[1] = { 0.0 }, rel[1] = { 0.0 };
    k.add(x.data(), n, taps.data(), dtaps.data(), 0.0, gt, rel, nullptr, 1, 3.0f, 0.25f,
          gr_complex(1, 0), nullptr, nullptr, 0, 0.0, nullptr, out.data());
    for (int i = 0; i < n; i++) // added to what out held (10)
        check_close(out[i], cd(10 + i + L - 2 + 0.25, 0), 1e-4);
}

BOOST_AUTO_TEST_CASE(element_phases_gains_and_rotor_modulation)
{
    // M = 3, cos = 0.5, psi_scale = pi: element m turns by m pi / 2; element 2 has gain 2j;
    // the rotor gain 1 + 2 t (linear between t = 0 and 1)
    const int L = 1, M = 3, n = 200;
    echo_synth k(L, M, fs);
    std::vector<gr_complex> x(n, gr_complex(0.5, 0)), taps(1, gr_complex(1, 0)), out(M * n, 0);
    const gr_complex gain[M] = { 1, 1, gr_complex(0, 2) };
    const double gt[2] = { -1.0, 5.0 }, rel[2] = { 0.0, 0.0 }, cosg[2] = { 0.5, 0.5 };
    const double rt[2] = { 0.0, 1.0 };
    const std::complex<double> rg[2] = { 1.0, 3.0 };
    k.add(x.data(), n, taps.data(), nullptr, 0.1, gt, rel, cosg, 2, 0, 0, gr_complex(1, 0), rt,
          rg, 2, M_PI, gain, out.data());
    for (int i = 0; i < n; i += 11) {
        const double t = 0.1 + i / fs;
        for (int m = 0; m < M; m++) {
            const cd g = m == 2 ? cd(0, 2) : cd(1, 0);
            check_close(out[m * n + i], 0.5 * (1 + 2 * t) * g * std::polar(1.0, m * M_PI / 2),
                        2e-5);
        }
    }
}

BOOST_AUTO_TEST_CASE(two_chunks_equal_one)
{
    // a curved phase on an uneven grid: chunking by time t0_s changes nothing
    const int L = 5, n = 300;
    echo_synth k(L, 2, fs);
    std::vector<gr_complex> x(2 * n + L - 1);
    for (size_t i = 0; i < x.size(); i++)
        x[i] = std::polar(1.0f, 0.37f * i);
    std::vector<gr_complex> taps(L), dtaps(L);
    for (int j = 0; j < L; j++) {
        taps[j] = gr_complex(0.1f * j, 0.2f);
        dtaps[j] = gr_complex(-0.05f, 0.01f * j);
    }
    const double gt[4] = { -0.01, 0.2, 0.35, 0.7 }, rel[4] = { 0.0, 3.0, -2.0, 1.0 };
    const double cosg[4] = { 0.1, 0.4, 0.9, -0.3 };
    std::vector<gr_complex> whole(2 * 2 * n, 0), a(2 * n, 0), b(2 * n, 0); // M = 2 rows
    k.add(x.data(), 2 * n, taps.data(), dtaps.data(), 0.0, gt, rel, cosg, 4, 0.1f, 0.2f,
          gr_complex(1, 1), nullptr, nullptr, 0, 2.0, nullptr, whole.data());
    k.add(x.data(), n, taps.data(), dtaps.data(), 0.0, gt, rel, cosg, 4, 0.1f, 0.2f,
          gr_complex(1, 1), nullptr, nullptr, 0, 2.0, nullptr, a.data());
    k.add(x.data() + n, n, taps.data(), dtaps.data(), n / fs, gt, rel, cosg, 4, 0.1f, 0.2f,
          gr_complex(1, 1), nullptr, nullptr, 0, 2.0, nullptr, b.data());
    for (int m = 0; m < 2; m++)
        for (int i = 0; i < n; i++) {
            check_close(whole[m * 2 * n + i], cd(a[m * n + i]), 1e-6);
            check_close(whole[m * 2 * n + n + i], cd(b[m * n + i]), 1e-6);
        }
}

BOOST_AUTO_TEST_CASE(bad_arguments_throw)
{
    BOOST_CHECK_THROW(echo_synth(0, 1, fs), std::invalid_argument);
    BOOST_CHECK_THROW(echo_synth(3, 0, fs), std::invalid_argument);
    BOOST_CHECK_THROW(echo_synth(3, 1, -1.0), std::invalid_argument);
    echo_synth k(1, 2, fs);
    gr_complex x[4] = {}, taps[1] = { 1 }, out[8] = {};
    const double gt[1] = { 0 }, rel[1] = { 0 };
    BOOST_CHECK_THROW(k.add(x, 4, taps, nullptr, 0, gt, rel, nullptr, 1, 0, 0, 1, nullptr,
                            nullptr, 0, 0, nullptr, out),
                      std::invalid_argument); // an array without its cos grid
}
