/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Known-answer tests of the overlap-reuse CAF kernel (with the CFAR on top).
// Run with --log_level=message to see the measured alias-rejection table.

#include "caf_kernel.h"
#include "caf_moments.h"
#include "cfar.h"
#include <boost/test/unit_test.hpp>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

using namespace gr::bistatic;

namespace {

constexpr double fs = 2.5e6;

struct signal_pair {
    std::vector<gr_complex> ref, surv;
};

// White complex Gaussian reference, unit power.
std::vector<gr_complex> white(size_t n, unsigned seed, float scale = 1.0f)
{
    std::mt19937 g(seed);
    std::normal_distribution<float> nd(0.0f, (float)M_SQRT1_2);
    std::vector<gr_complex> x(n);
    for (auto& v : x)
        v = gr_complex(nd(g), nd(g)) * scale;
    return x;
}

// Adds a * ref[n - delay] * exp(j 2 pi f n / fs) to surv.
void add_echo(std::vector<gr_complex>& surv,
              const std::vector<gr_complex>& ref,
              double amp,
              double doppler_hz,
              int delay,
              double phase = 0.0)
{
    for (size_t n = delay; n < surv.size(); n++) {
        const double ph = 2 * M_PI * doppler_hz * n / fs + phase;
        surv[n] += ref[n - delay] * gr_complex((float)(amp * std::cos(ph)), (float)(amp * std::sin(ph)));
    }
}

struct hop_out {
    uint64_t hop;
    uint32_t flags;
    double centre;
    std::vector<cfar_detection> dets;
    cfar_detection baseline;
    std::vector<float> coarse;
};

// Runs kernel + CFAR like the block does (max over delay), in uneven chunks.
std::vector<hop_out> run(caf_kernel& k,
                         const cfar& c,
                         const std::vector<gr_complex>& ref,
                         const std::vector<std::vector<gr_complex>>& surv,
                         size_t chunk = 77777)
{
    std::vector<hop_out> out;
    const int nb = k.doppler_bins();
    auto cb = [&](const caf_kernel& kk) {
        hop_out h;
        h.hop = kk.hop_index();
        h.flags = kk.window_flags();
        h.centre = kk.window_centre_sample();
        if (kk.window_valid()) {
            h.coarse.resize(nb);
            std::vector<const float*> fine(nb);
            for (int b = 0; b < nb; b++) {
                int best = 0;
                for (int t = 1; t < kk.delay_bins(); t++)
                    if (kk.fine_stat(t)[2 * b] > kk.fine_stat(best)[2 * b])
                        best = t;
                h.coarse[b] = kk.fine_stat(best)[2 * b];
                fine[b] = kk.fine_stat(best);
            }
            c.detect(h.coarse.data(), fine, h.dets, h.baseline);
        }
        out.push_back(h);
    };
    std::vector<const gr_complex*> p(surv.size());
    for (size_t pos = 0; pos < ref.size(); pos += chunk) {
        const size_t n = std::min(chunk, ref.size() - pos);
        for (size_t m = 0; m < surv.size(); m++)
            p[m] = surv[m].data() + pos;
        k.process(ref.data() + pos, p.data(), n, cb);
    }
    return out;
}

bool has_detection_near(const hop_out& h, double f, double tol)
{
    for (const auto& d : h.dets)
        if (std::abs(d.doppler_hz - f) <= tol)
            return true;
    return false;
}

// Highest coarse |R| in the span, excluding bins within `skip` bins of f_skip.
double max_in_span(const caf_kernel& k, int delay, double f_skip = 1e9, int skip = 0)
{
    const float* st = k.fine_stat(delay);
    double mx = 0;
    for (int j = 0; j < k.fine_bins(); j++) {
        const double f = (j - caf_kernel::oversample * k.half_bins()) * k.fine_bin_hz();
        if (std::abs(f - f_skip) <= skip * k.bin_hz())
            continue;
        mx = std::max(mx, (double)st[j]);
    }
    return mx;
}

} // namespace

BOOST_AUTO_TEST_CASE(design_defaults)
{
    caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
    BOOST_CHECK_EQUAL(k.doppler_bins(), 201);
    BOOST_CHECK_EQUAL(k.hop_samples(), 125000u);
    BOOST_CHECK_EQUAL(k.hops_per_window(), 10);
    BOOST_CHECK_CLOSE(k.decimated_rate_hz(), 2000.0, 1e-9); // >= 6 * 200 Hz, divides the hop
    BOOST_CHECK_EQUAL(k.stage1_decimation(), 50);
    BOOST_CHECK_EQUAL(k.window_decimated(), 1000);
    BOOST_CHECK_EQUAL(k.fft_size(), 2000);
    BOOST_CHECK_EQUAL(k.fine_bins(), 401);
    BOOST_TEST_MESSAGE("D1=" << k.stage1_decimation() << " D2=" << k.stage2_decimation()
                             << " L2=" << k.stage2_taps() << " fd=" << k.decimated_rate_hz()
                             << " group delay=" << k.group_delay_samples() << " samples");
    // the real capture's rate
    caf_kernel k2(1.92e6, 1, 0.5, 0.05, 200.0, 4);
    BOOST_CHECK(k2.decimated_rate_hz() >= 1200.0);
    BOOST_CHECK_EQUAL(k2.hop_samples() % (size_t)k2.decimation(), 0u);
}

BOOST_AUTO_TEST_CASE(invalid_parameters_name_the_parameter)
{
    auto msg = [](auto f) -> std::string {
        try {
            f();
        } catch (const std::invalid_argument& e) {
            return e.what();
        }
        return "";
    };
    BOOST_CHECK(msg([] { caf_kernel(fs, 1, 0.5, 0.03, 200, 4); }).find("window_s") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(fs, 1, 0.5, 0.05 + 1e-7, 200, 4); }).find("hop_s") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(1000.3, 1, 0.5, 0.05, 100, 4); }).find("hop_s") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(1000.0, 1, 0.5, 0.05, 200, 4); }).find("max_doppler_hz") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(fs, 1, 0.5, 0.05, 0.0, 4); }).find("max_doppler_hz") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(fs, 1, 0.5, 0.05, 200, 0); }).find("delay_bins") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(fs, 0, 0.5, 0.05, 200, 4); }).find("num_surveillance") != std::string::npos);
    BOOST_CHECK(msg([] { caf_kernel(-1.0, 1, 0.5, 0.05, 200, 4); }).find("sample_rate_hz") != std::string::npos);
}

// Surveillance = an in-band tone, or an out-of-span tone, with ref = 1: then z is
// the tone itself and any |R| inside +-200 Hz from the out-of-span tone is alias
// (or leakage). Rejection = in-band peak over the worst out-of-span image.
BOOST_AUTO_TEST_CASE(alias_rejection)
{
    for (const double rate : { 2.5e6, 1.92e6 }) {
        const size_t hop = (size_t)(0.05 * rate), n = hop * 12;
        std::vector<gr_complex> ref(n, gr_complex(1, 0));
        caf_kernel design(rate, 1, 0.5, 0.05, 200.0, 1);
        BOOST_TEST_MESSAGE("fs " << rate << ": fd " << design.decimated_rate_hz() << " Hz, D1 "
                                 << design.stage1_decimation() << ", FIR "
                                 << design.stage2_taps() << " taps");
        auto measure = [&](double f_tone) {
            caf_kernel k(rate, 1, 0.5, 0.05, 200.0, 1);
            std::vector<gr_complex> s(n);
            for (size_t i = 0; i < n; i++)
                s[i] = std::polar(1.0f, (float)std::fmod(2 * M_PI * f_tone * i / rate, 2 * M_PI));
            const gr_complex* p[1] = { s.data() };
            double worst = 0;
            k.process(ref.data(), p, n, [&](const caf_kernel& kk) {
                if (kk.window_valid())
                    worst = std::max(worst, max_in_span(kk, 0));
            });
            return worst;
        };
        const double inband = measure(50.0);
        BOOST_CHECK_CLOSE(inband, 1.0, 1.0); // |R| = |a| * mean|ref|^2
        const double fd = design.decimated_rate_hz();
        const double f1 = rate / design.stage1_decimation(); // CIC-2 nulls
        std::vector<double> tones = { 800,    -800,   1000,    1200,   1600,   1800,
                                      1850,   1900,   2000,    -2000,  2200,   3000,
                                      4000,   5000,   10000,   25000,  49900,  50000,
                                      50100,  100050, 250000,  612345, fd - 200, fd - 100,
                                      fd,     2 * fd - 150,    -(fd - 120),    rate / 2 - 100,
                                      f1 - 100, f1 + 100, -2 * f1 + 150, 3 * f1 - 50 };
        double min_rej = 1e9;
        for (double f : tones) {
            const double rej = 20 * std::log10(inband / std::max(measure(f), 1e-30));
            BOOST_TEST_MESSAGE("fs " << rate << ": alias rejection, tone at " << f << " Hz: " << rej
                                     << " dB");
            min_rej = std::min(min_rej, rej);
            // 800 Hz (rotor lines) and everything else: stated rejection >= 95 dB
            BOOST_CHECK_MESSAGE(rej >= 95.0, "tone " << f << " Hz: only " << rej << " dB");
        }
        BOOST_TEST_MESSAGE("fs " << rate << ": worst alias rejection " << min_rej << " dB");
    }
}

BOOST_AUTO_TEST_CASE(doppler_accuracy_high_snr)
{
    const size_t n = 125000 * 14;
    auto ref = white(n, 1);
    for (double f_true : { 37.3, 50.0, -120.7, 150.25 }) {
        for (int delay : { 0, 3 }) {
            auto surv = white(n, 2, 0.03f); // noise -30 dB below the echo
            add_echo(surv, ref, 1.0, f_true, delay, 0.3);
            caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
            cfar c(k.half_bins(), k.bin_hz(), 2, 3.0, 8, 2, 4.0);
            auto hops = run(k, c, ref, { surv });
            int checked = 0;
            for (const auto& h : hops) {
                if (h.flags)
                    continue;
                BOOST_REQUIRE_EQUAL(h.dets.size(), 1u);
                BOOST_CHECK_SMALL(h.dets[0].doppler_hz - f_true, 0.1);
                BOOST_CHECK_SMALL(h.baseline.doppler_hz - f_true, 0.1);
                BOOST_CHECK_CLOSE(h.dets[0].magnitude, 1.0, 5.0);
                checked++;
            }
            BOOST_CHECK_EQUAL(checked, 5);
        }
    }
}

// Both implementations of the stage-1 moments against the definition, in double precision:
// S_g = sum_i z_g[i], T_g = sum_i i z_g[i], z_g[n] = s[n] conj(r[n - g]); odd and even d1.
BOOST_AUTO_TEST_CASE(stage1_moments_match_their_definition)
{
    for (int d1 : { 50, 7 }) {
        const size_t nblocks = 9, n = nblocks * d1;
        auto s = white(n, 11), r = white(n + 3, 12);
        std::vector<gr_complex> rs;
        for (auto v : r)
            rs.push_back(gr_complex(v.imag(), v.real()));
        for (auto fn : { caf_moments_portable, caf_moments_best() }) {
            std::vector<gr_complex> out(8 * nblocks);
            fn(s.data(), r.data(), rs.data(), d1, nblocks, out.data());
            for (size_t b = 0; b < nblocks; b++)
                for (int g = 0; g < 4; g++) {
                    std::complex<double> S = 0, T = 0;
                    for (int i = 0; i < d1; i++) {
                        const size_t k = b * d1 + i;
                        const std::complex<double> z = std::complex<double>(s[k]) *
                                                       std::conj(std::complex<double>(r[k + 3 - g]));
                        S += z;
                        T += (double)i * z;
                    }
                    BOOST_REQUIRE_SMALL(std::abs(std::complex<double>(out[8 * b + 2 * g]) - S),
                                        1e-4 * (1 + std::abs(S)) + 1e-4);
                    BOOST_REQUIRE_SMALL(std::abs(std::complex<double>(out[8 * b + 2 * g + 1]) - T),
                                        1e-4 * d1 * (1 + std::abs(S)));
                }
        }
    }
}

// The products are reduced four delays per pass; with delay_bins not a multiple of four the
// last pass overlaps the one before (6) or reaches past the last delay (1, 2): every delay's
// statistic must be what an 8-delay kernel computes for it, and an echo at the last delay
// must show there at its Doppler.
BOOST_AUTO_TEST_CASE(delay_counts_not_a_multiple_of_four)
{
    const size_t n = 125000 * 12;
    auto ref = white(n, 7);
    auto surv = white(n, 8, 0.03f);
    add_echo(surv, ref, 1.0, 61.5, 5, 0.2);
    add_echo(surv, ref, 0.5, -33.0, 1, 1.0);
    std::vector<std::vector<float>> full; // 8 delays, last valid hop
    for (int bins : { 8, 6, 2, 1 }) {
        caf_kernel k(fs, 1, 0.5, 0.05, 200.0, bins);
        std::vector<std::vector<float>> last;
        auto cb = [&](const caf_kernel& kk) {
            if (!kk.window_valid())
                return;
            last.assign(bins, {});
            for (int t = 0; t < bins; t++)
                last[t].assign(kk.fine_stat(t), kk.fine_stat(t) + kk.fine_bins());
        };
        const gr_complex* p = surv.data();
        k.process(ref.data(), &p, n, cb);
        BOOST_REQUIRE_EQUAL(last.size(), (size_t)bins);
        if (bins == 8) {
            full = last;
            // the echoes at their delays and Doppler: 61.5 Hz at delay 5, -33 Hz at delay 1
            for (auto [delay, f] : { std::pair<int, double>{ 5, 61.5 }, { 1, -33.0 } }) {
                const auto& st = last[delay];
                const int peak = (int)(std::max_element(st.begin(), st.end()) - st.begin());
                const double f_peak =
                    (peak - caf_kernel::oversample * k.half_bins()) * k.fine_bin_hz();
                BOOST_CHECK_SMALL(f_peak - f, 1.0);
            }
            continue;
        }
        for (int t = 0; t < bins; t++)
            for (int j = 0; j < k.fine_bins(); j++)
                BOOST_REQUIRE_CLOSE(last[t][j], full[t][j], 1e-3);
    }
}

BOOST_AUTO_TEST_CASE(two_echoes_6hz_apart)
{
    const size_t n = 125000 * 12;
    auto ref = white(n, 3);
    for (double f1 : { 40.0, 40.7, -81.3 }) {
        auto surv = white(n, 4, 0.1f);
        add_echo(surv, ref, 1.0, f1, 1, 0.0);
        add_echo(surv, ref, 0.7, f1 + 6.0, 2, 1.0);
        caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
        cfar c(k.half_bins(), k.bin_hz(), 2, 3.0, 8, 2, 4.0);
        auto hops = run(k, c, ref, { surv });
        for (const auto& h : hops) {
            if (h.flags)
                continue;
            BOOST_CHECK_MESSAGE(has_detection_near(h, f1, 0.5), "echo at " << f1);
            BOOST_CHECK_MESSAGE(has_detection_near(h, f1 + 6.0, 0.5), "echo at " << f1 + 6);
            BOOST_CHECK_EQUAL(h.dets.size(), 2u);
        }
    }
}

// The notch (default min_doppler_hz = 2 Hz on the 2 Hz grid): an echo at 1 Hz, stronger than
// one at 10 Hz, fills the 2 Hz bin with its skirt. Only the 10 Hz echo is detected, and no
// refined frequency (detections, baseline) lies inside the notch.
BOOST_AUTO_TEST_CASE(echo_inside_the_notch_not_detected)
{
    const size_t n = 2500000; // 1 s: 11 full windows
    auto ref = white(n, 11);
    auto surv = white(n, 12, 0.1f);
    add_echo(surv, ref, 1.0, 1.0, 1, 0.0);
    add_echo(surv, ref, 0.5, 10.0, 2, 0.7);
    caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
    cfar c(k.half_bins(), k.bin_hz(), 2, 2.6, 8, 2, 2.0, 2);
    const auto hops = run(k, c, ref, { surv });
    int checked = 0;
    for (const auto& h : hops) {
        if (h.flags || h.coarse.empty())
            continue;
        checked++;
        BOOST_CHECK_MESSAGE(has_detection_near(h, 10.0, 0.25), "hop " << h.hop << ": 10 Hz");
        for (const auto& d : h.dets) {
            BOOST_CHECK_MESSAGE(std::abs(d.doppler_hz) >= 2.0,
                                "hop " << h.hop << ": detection at " << d.doppler_hz << " Hz");
            BOOST_CHECK_MESSAGE(std::abs(d.doppler_hz - 10.0) <= 0.25,
                                "hop " << h.hop << ": spurious " << d.doppler_hz << " Hz");
        }
        BOOST_CHECK_MESSAGE(std::abs(h.baseline.doppler_hz) >= 2.0,
                            "hop " << h.hop << ": baseline at " << h.baseline.doppler_hz);
        BOOST_CHECK_CLOSE(h.baseline.doppler_hz, 10.0, 2.5); // the highest outside: 10 Hz
    }
    BOOST_CHECK_GE(checked, 10);
}

// A strong rotor line at +-800 Hz: no detection in the span, image below the
// stated rejection.
BOOST_AUTO_TEST_CASE(rotor_line_800hz_not_detected)
{
    const size_t n = 125000 * 12;
    auto ref = white(n, 5);
    auto surv = white(n, 6, 0.01f);
    add_echo(surv, ref, 1.0, 800.0, 0);
    add_echo(surv, ref, 1.0, -800.0, 1);
    add_echo(surv, ref, 0.03, 60.0, 2); // weak real echo, 30 dB below the lines
    caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
    cfar c(k.half_bins(), k.bin_hz(), 2, 3.0, 8, 2, 4.0);
    auto hops = run(k, c, ref, { surv });
    for (const auto& h : hops) {
        if (h.flags)
            continue;
        BOOST_CHECK_EQUAL(h.dets.size(), 1u);
        BOOST_CHECK(has_detection_near(h, 60.0, 0.2));
    }
}

// Window centre: the echo's Doppler steps from -100 Hz to +100 Hz at a sample
// T0. With a Hann window centred at c, the two peaks have amplitudes F and 1-F,
// F = Hann mass before T0; centred exactly on T0 they are equal. Checks the group
// delay bookkeeping to ~0.2 ms.
BOOST_AUTO_TEST_CASE(window_centre_time)
{
    const size_t n = 125000 * 16;
    auto ref = white(n, 7);
    caf_kernel probe(fs, 1, 0.5, 0.05, 200.0, 1);
    // centre of hop 12's window, computed before running
    const double t0 = ((12 + 1) * 125000.0 - 1 - probe.group_delay_samples()) -
                      0.5 * (probe.window_decimated() - 1) * probe.decimation();
    std::vector<gr_complex> surv(n);
    double ph = 0;
    for (size_t i = 0; i < n; i++) {
        const double f = i < t0 ? -100.0 : 100.0;
        surv[i] = ref[i] * std::polar(1.0f, (float)ph);
        ph = std::fmod(ph + 2 * M_PI * f / fs, 2 * M_PI);
    }
    caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 1);
    const gr_complex* p[1] = { surv.data() };
    int checked = 0;
    k.process(ref.data(), p, n, [&](const caf_kernel& kk) {
        if (!kk.window_valid() || kk.hop_index() < 11 || kk.hop_index() > 13)
            return;
        const int kq = 2 * kk.half_bins();
        const int j100 = (int)std::lround(100.0 / kk.fine_bin_hz());
        const double a_neg = kk.fine_stat(0)[kq - j100], a_pos = kk.fine_stat(0)[kq + j100];
        // Hann mass before T0 for a window of length W centred at c
        const double x = (t0 - kk.window_centre_sample()) / (0.5 * fs); // in windows
        const double F = std::clamp(0.5 + x + std::sin(2 * M_PI * x) / (2 * M_PI), 0.0, 1.0);
        const double want_db = 20 * std::log10(F / (1 - F));
        const double got_db = 20 * std::log10(a_neg / a_pos);
        BOOST_TEST_MESSAGE("hop " << kk.hop_index() << ": -100/+100 Hz ratio " << got_db
                                  << " dB, expected " << want_db);
        BOOST_CHECK_SMALL(got_db - want_db, 0.06);
        checked++;
    });
    BOOST_CHECK_EQUAL(checked, 3);
}

// NaN, all-zero and burst hops: the windows containing them are flagged, and
// once they have left the window the output is the clean one again.
BOOST_AUTO_TEST_CASE(bad_hops_flagged_then_clean)
{
    const size_t hop = 125000, n = hop * 30;
    auto ref = white(n, 8);
    auto clean = white(n, 9);
    for (auto& v : clean)
        v *= 0.1f;
    add_echo(clean, ref, 1.0, 70.3, 1);

    struct variant {
        const char* name;
        uint32_t flag;
        int hop;
    };
    for (const variant& var : { variant{ "nan", CAF_FLAG_NONFINITE, 12 },
                                variant{ "zero", CAF_FLAG_ZERO, 13 },
                                variant{ "burst", CAF_FLAG_BURST, 14 } }) {
        auto r = ref;
        auto s = clean;
        const size_t a = var.hop * hop + 1000;
        if (var.flag == CAF_FLAG_NONFINITE) {
            s[a] = gr_complex(NAN, 0);
            r[a + 10] = gr_complex(INFINITY, 0);
        } else if (var.flag == CAF_FLAG_ZERO) {
            std::fill(r.begin() + var.hop * hop, r.begin() + (var.hop + 1) * hop, gr_complex(0));
        } else {
            for (size_t i = a; i < a + 2000; i++)
                s[i] *= 1e4f; // +80 dB for 1.6 % of the hop: hop power +62 dB
        }
        caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 4);
        cfar c(k.half_bins(), k.bin_hz(), 2, 3.0, 8, 2, 4.0);
        auto hops = run(k, c, r, { s }, 100003);
        BOOST_REQUIRE_EQUAL(hops.size(), 30u);
        for (const auto& h : hops) {
            const bool contains = (int)h.hop >= var.hop && (int)h.hop < var.hop + 10;
            if (h.hop < 9)
                continue;
            if (contains) {
                BOOST_CHECK_MESSAGE(h.flags & var.flag,
                                    var.name << ": hop " << h.hop << " flags " << h.flags);
                BOOST_CHECK(h.dets.empty());
            } else {
                BOOST_CHECK_MESSAGE(h.flags == 0, var.name << ": hop " << h.hop << " flags " << h.flags);
                BOOST_REQUIRE_EQUAL(h.dets.size(), 1u);
                BOOST_CHECK_SMALL(h.dets[0].doppler_hz - 70.3, 0.1);
                BOOST_CHECK_CLOSE(h.dets[0].magnitude, 1.0, 5.0);
                for (float x : h.coarse)
                    BOOST_CHECK(std::isfinite(x));
            }
        }
    }
}

BOOST_AUTO_TEST_CASE(gap_flags_the_windows_spanning_it)
{
    const size_t hop = 125000, n = hop * 25;
    auto ref = white(n, 10);
    auto surv = white(n, 11);
    add_echo(surv, ref, 1.0, -33.0, 0);
    caf_kernel k(fs, 1, 0.5, 0.05, 200.0, 2);
    std::vector<uint32_t> flags;
    auto cb = [&](const caf_kernel& kk) { flags.push_back(kk.window_flags()); };
    const gr_complex* p[1] = { surv.data() };
    const size_t g = 11 * hop + 4321;
    k.process(ref.data(), p, g, cb);
    k.mark_gap();
    const gr_complex* p2[1] = { surv.data() + g };
    k.process(ref.data() + g, p2, n - g, cb);
    BOOST_REQUIRE_EQUAL(flags.size(), 25u);
    for (size_t h = 9; h < 25; h++) {
        const bool spans = h >= 11 && h < 21;
        BOOST_CHECK_EQUAL((flags[h] & CAF_FLAG_GAP) != 0, spans);
        if (!spans)
            BOOST_CHECK_EQUAL(flags[h], 0u);
    }
    BOOST_CHECK_EQUAL(caf_flags_to_string(CAF_FLAG_GAP | CAF_FLAG_BURST), "gap,burst");
}

// Plane wave on a 4-element array: every element's CAF at the peak differs from
// element 0 by the geometric phase.
BOOST_AUTO_TEST_CASE(array_snapshot_phase)
{
    const size_t n = 125000 * 11;
    auto ref = white(n, 12);
    const double step = 1.234; // rad per element
    std::vector<std::vector<gr_complex>> surv;
    for (int m = 0; m < 4; m++) {
        auto s = white(n, 20 + m);
        for (auto& v : s)
            v *= 0.05f;
        add_echo(s, ref, 1.0, 25.6, 1, m * step);
        surv.push_back(s);
    }
    caf_kernel k(fs, 4, 0.5, 0.05, 200.0, 3);
    cfar c(k.half_bins(), k.bin_hz(), 2, 3.0, 8, 2, 4.0);
    int checked = 0;
    std::vector<const gr_complex*> p = { surv[0].data(), surv[1].data(), surv[2].data(), surv[3].data() };
    k.process(ref.data(), p.data(), n, [&](const caf_kernel& kk) {
        if (!kk.window_valid())
            return;
        const int kq = 2 * kk.half_bins();
        const int j = kq + (int)std::lround(25.6 / kk.fine_bin_hz());
        for (int m = 1; m < 4; m++) {
            const double d = std::arg(kk.fine_value(1, m, j) * std::conj(kk.fine_value(1, 0, j)));
            BOOST_CHECK_SMALL(std::remainder(d - m * step, 2 * M_PI), 0.02);
        }
        checked++;
    });
    BOOST_CHECK_EQUAL(checked, 2);
}
