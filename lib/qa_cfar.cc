/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Known-answer tests of the adaptive threshold and the sub-bin refinement.

#include "cfar.h"
#include <algorithm>
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

using namespace gr::bistatic;

namespace {
constexpr int K = 100; // 201 bins of 2 Hz
constexpr double df = 2.0;

std::vector<cfar_detection> detect(const cfar& c, const std::vector<float>& x, cfar_detection* base = nullptr)
{
    std::vector<cfar_detection> d;
    cfar_detection b;
    c.detect(x.data(), {}, d, b);
    if (base)
        *base = b;
    return d;
}

// |DTFT| of a Hann-tapered tone (N samples, the kernel's taper) at f (bins),
// tone at f0 (bins, of the N-sample window).
double hann_tone(int n, double f0, double f)
{
    std::complex<double> acc = 0, wsum = 0;
    for (int i = 0; i < n; i++) {
        const double w = 0.5 - 0.5 * std::cos(2 * M_PI * (i + 0.5) / n);
        acc += w * std::polar(1.0, 2 * M_PI * (f0 - f) * i / n);
        wsum += w;
    }
    return std::abs(acc / wsum);
}
} // namespace

BOOST_AUTO_TEST_CASE(threshold_is_the_papers_sum_including_the_cell)
{
    cfar c(K, df, 1, 3.0, 8, 0, 0.0);
    std::vector<float> x(2 * K + 1, 1.0f);
    x[150] = 10.0f;
    // beta = gamma/(2P+1) * (10 + 16 * 1)
    BOOST_CHECK_CLOSE(c.threshold(x.data(), 150), 3.0 / 17.0 * 26.0, 1e-9);
    auto d = detect(c, x);
    BOOST_REQUIRE_EQUAL(d.size(), 1u);
    BOOST_CHECK_EQUAL(d[0].bin, 150);
    BOOST_CHECK_CLOSE(d[0].doppler_hz, 100.0, 1e-9);
    BOOST_CHECK_CLOSE(d[0].threshold, 3.0 / 17.0 * 26.0, 1e-9);
    BOOST_CHECK_CLOSE(d[0].snr_db, 20.0, 1e-6); // 10^2 over a median of 1

    // the cell in its own sum: with gamma near 2P+1 = 17 a lone cell needs
    // x >= gamma/(17 - gamma) * 16 = 2704 (gamma = 16.9)
    cfar strict(K, df, 1, 16.9, 8, 0, 0.0);
    x[150] = 2600.0f;
    BOOST_CHECK(detect(strict, x).empty());
    x[150] = 2800.0f;
    BOOST_CHECK_EQUAL(detect(strict, x).size(), 1u);
}

BOOST_AUTO_TEST_CASE(guard_cells_left_out_and_normalised)
{
    cfar c(K, df, 1, 3.0, 8, 2, 0.0);
    std::vector<float> x(2 * K + 1, 1.0f);
    x[60] = 10.0f;
    x[59] = x[61] = 5.0f;
    x[58] = x[62] = 2.0f;
    // S = {0} U {3..8 each side}: 13 cells, 10 + 12
    BOOST_CHECK_CLOSE(c.threshold(x.data(), 60), 3.0 / 13.0 * 22.0, 1e-9);
    auto d = detect(c, x);
    BOOST_REQUIRE_EQUAL(d.size(), 1u);
    BOOST_CHECK_EQUAL(d[0].bin, 60);
    // without guard, the main lobe raises beta to 3/17*(10+10+4+12) = 6.35
    cfar ng(K, df, 1, 3.0, 8, 0, 0.0);
    BOOST_CHECK_CLOSE(ng.threshold(x.data(), 60), 3.0 / 17.0 * 36.0, 1e-9);
    // at the span edge only the cells inside the span count
    BOOST_CHECK_CLOSE(c.threshold(x.data(), 1), 3.0 * (1.0 + 6.0) / 7.0, 1e-9);
}

BOOST_AUTO_TEST_CASE(local_maximum_edges_and_notch)
{
    cfar c(K, df, 1, 2.0, 8, 2, 4.0);
    std::vector<float> x(2 * K + 1, 1.0f);
    x[K] = 100.0f;     // 0 Hz: notch
    x[K + 1] = 90.0f;  // 2 Hz: notch (|f| < 4)
    x[K + 2] = 20.0f;  // 4 Hz: outside the notch, a local max once the notch is ignored? no:
                       // its neighbour K+1 is larger, so it is not a local maximum
    x[K - 30] = 8.0f;  // plateau of two equal cells: exactly one detection
    x[K - 29] = 8.0f;
    x[0] = 50.0f;      // span edge: never a detection
    x[2 * K] = 50.0f;
    cfar_detection base;
    auto d = detect(c, x, &base);
    BOOST_REQUIRE_EQUAL(d.size(), 1u);
    BOOST_CHECK_EQUAL(d[0].bin, K - 30);
    // baseline: highest outside the notch (the edge bins count)
    BOOST_CHECK_EQUAL(base.bin, 0);
    BOOST_CHECK(c.in_notch(K) && c.in_notch(K + 1) && c.in_notch(K - 1));
    BOOST_CHECK(!c.in_notch(K + 2));
    c.set_min_doppler_hz(0.0);
    d = detect(c, x, &base);
    BOOST_CHECK_EQUAL(base.bin, K);
    BOOST_CHECK(std::any_of(d.begin(), d.end(), [](const cfar_detection& e) { return e.bin == K; }));
}

BOOST_AUTO_TEST_CASE(invalid_parameters)
{
    auto msg = [](auto f) -> std::string {
        try {
            f();
        } catch (const std::invalid_argument& e) {
            return e.what();
        }
        return "";
    };
    BOOST_CHECK(msg([] { cfar(K, df, 2, 1.0, 8, 2, 4); }).find("gamma") != std::string::npos);
    BOOST_CHECK(msg([] { cfar(K, df, 2, 13.0, 8, 2, 4); }).find("gamma") != std::string::npos);
    BOOST_CHECK(msg([] { cfar(K, df, 2, 3.0, 0, 0, 4); }).find("cfar_cells") != std::string::npos);
    BOOST_CHECK(msg([] { cfar(K, df, 2, 3.0, 8, 8, 4); }).find("guard_cells") != std::string::npos);
    BOOST_CHECK(msg([] { cfar(K, df, 2, 3.0, 8, 2, -1); }).find("min_doppler_hz") != std::string::npos);
    cfar c(K, df, 2, 3.0, 8, 2, 4);
    BOOST_CHECK_THROW(c.set_gamma(0.5), std::invalid_argument);
    BOOST_CHECK_EQUAL(c.gamma(), 3.0);
    BOOST_CHECK_THROW(c.set_min_doppler_hz(500.0), std::invalid_argument);
}

// Bias of the refinement for the kernel's Hann taper (1000 decimated samples),
// with the fine grid at 2x and without it. Printed for docs/detector.md.
BOOST_AUTO_TEST_CASE(refinement_bias_hann)
{
    const int n = 1000, q = 2;
    cfar fine_cfar(K, df, q, 3.0, 8, 2, 4.0);
    cfar coarse_cfar(K, df, 1, 3.0, 8, 2, 4.0);
    double worst_fine = 0, worst_coarse = 0;
    for (double off = 0.0; off < 1.0; off += 0.05) {
        const double f0 = 40.0 + off; // bins from -K
        std::vector<float> coarse(2 * K + 1), fine(2 * q * K + 1);
        for (int j = 0; j < 2 * q * K + 1; j++)
            fine[j] = (float)hann_tone(n, f0, (double)j / q - K);
        for (int k = 0; k < 2 * K + 1; k++)
            coarse[k] = fine[q * k];
        std::vector<cfar_detection> d;
        cfar_detection b;
        std::vector<const float*> fp(2 * K + 1, fine.data());
        fine_cfar.detect(coarse.data(), fp, d, b);
        const double err_fine = b.doppler_hz / df - f0;
        coarse_cfar.detect(coarse.data(), {}, d, b);
        const double err_coarse = b.doppler_hz / df - f0;
        worst_fine = std::max(worst_fine, std::abs(err_fine));
        worst_coarse = std::max(worst_coarse, std::abs(err_coarse));
    }
    BOOST_TEST_MESSAGE("refinement bias (Hann): 2x grid max " << worst_fine
                       << " bin, 1x grid max " << worst_coarse << " bin");
    BOOST_CHECK_LT(worst_fine, 0.01);   // 0.02 Hz at 2 Hz bins
    BOOST_CHECK_LT(worst_coarse, 0.05); // documented, not used
}

BOOST_AUTO_TEST_CASE(parabola_on_log_is_exact_for_a_gaussian)
{
    // a Gaussian peak is a parabola in log: no bias at all
    std::vector<float> g(11);
    const double mu = 5.3;
    for (int i = 0; i < 11; i++)
        g[i] = (float)std::exp(-0.5 * (i - mu) * (i - mu) / 1.7);
    double pk;
    const double d = cfar::parabolic_log(g.data(), 11, 5, &pk);
    BOOST_CHECK_SMALL(5 + d - mu, 1e-5);
    BOOST_CHECK_CLOSE(pk, 1.0, 1e-3);
}

BOOST_AUTO_TEST_CASE(censored_cells_keep_a_strong_neighbour_from_masking)
{
    // a walker's echo (|R| 40) four bins from the drone's (|R| 6) on unit noise
    std::vector<float> x(2 * K + 1, 1.0f);
    x[120] = 6.0f;
    x[124] = 40.0f;
    x[123] = x[125] = 20.0f; // its Hann main lobe
    const cfar paper(K, df, 1, 2.6, 8, 2, 0.0, 0);
    const cfar censored(K, df, 1, 2.6, 8, 2, 0.0, 2);
    // paper: beta = 2.6/13 * (6 + 9*1 + 20 + 40 + 20) = 19 > 6: the drone is masked
    BOOST_CHECK_CLOSE(paper.threshold(x.data(), 120), 2.6 / 13.0 * 95.0, 1e-9);
    // censored: the two largest neighbours (40, 20) out: 2.6/11 * (6 + 9*1 + 20) = 8.3
    BOOST_CHECK_CLOSE(censored.threshold(x.data(), 120), 2.6 / 11.0 * 35.0, 1e-9);
    auto bins = [](const std::vector<cfar_detection>& d) {
        std::vector<int> b;
        for (const auto& e : d)
            b.push_back(e.bin);
        return b;
    };
    const auto p = bins(detect(paper, x));
    BOOST_CHECK(std::find(p.begin(), p.end(), 120) == p.end());
    BOOST_CHECK(std::find(p.begin(), p.end(), 124) != p.end());
    x[120] = 12.0f; // twice as strong: beta 2.6/11 * 41 = 9.7 -> detected with censoring
    const auto c = bins(detect(censored, x));
    BOOST_CHECK(std::find(c.begin(), c.end(), 120) != c.end());
    BOOST_CHECK(std::find(c.begin(), c.end(), 124) != c.end());
    // the gamma bound counts the censored cells
    BOOST_CHECK_THROW(cfar(K, df, 1, 11.0, 8, 2, 0.0, 2), std::invalid_argument);
    BOOST_CHECK_THROW(cfar(K, df, 1, 2.6, 8, 2, 0.0, 12), std::invalid_argument);
}
