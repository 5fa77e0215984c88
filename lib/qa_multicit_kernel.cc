/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Known-answer tests of the Multi-CIT canceller kernel (docs/canceller.md has the figures).

#include "multicit_kernel.h"
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

using gr::bistatic::multicit_kernel;
typedef std::complex<float> cf;
typedef std::vector<cf> cvec;

namespace {

// LTE-like OFDM: random QPSK on `used` subcarriers around DC of an nfft grid, cyclic prefix
cvec ofdm(size_t n, int nfft, int used, int ncp, unsigned seed)
{
    std::mt19937 g(seed);
    std::uniform_int_distribution<int> bit(0, 1);
    cvec out;
    out.reserve(n + nfft + ncp);
    std::vector<std::complex<double>> sym(nfft);
    const double norm = 1.0 / std::sqrt((double)used);
    while (out.size() < n) {
        std::vector<std::complex<double>> X(nfft, 0.0);
        for (int i = 0; i < used; i++) {
            int k = i - used / 2;
            if (k >= 0)
                k++; // skip DC as LTE does
            X[(k + nfft) % nfft] = std::complex<double>(bit(g) ? 1 : -1, bit(g) ? 1 : -1) *
                                   std::sqrt(0.5) * norm;
        }
        for (int t = 0; t < nfft; t++) { // direct IDFT: tests only
            std::complex<double> a = 0;
            for (int k = 0; k < nfft; k++)
                if (X[k] != 0.0)
                    a += X[k] * std::polar(1.0, 2 * M_PI * k * t / nfft);
            sym[t] = a;
        }
        for (int t = nfft - ncp; t < nfft; t++)
            out.push_back(cf(sym[t]));
        for (int t = 0; t < nfft; t++)
            out.push_back(cf(sym[t]));
    }
    out.resize(n);
    return out;
}

cvec noise(size_t n, double power, unsigned seed)
{
    std::mt19937 g(seed);
    std::normal_distribution<float> nd(0.0f, (float)std::sqrt(power / 2));
    cvec v(n);
    for (auto& s : v)
        s = cf(nd(g), nd(g));
    return v;
}

double power(const cvec& v, size_t a, size_t b)
{
    double p = 0;
    for (size_t i = a; i < b; i++)
        p += std::norm(std::complex<double>(v[i]));
    return p / (double)(b - a);
}

// y[n] += sum_k h[k] x[n-k] e^{j 2 pi f n / fs}
void add_path(cvec& y, const cvec& x, int delay, cf gain, double f_hz = 0, double fs = 1)
{
    for (size_t n = delay; n < y.size(); n++)
        y[n] += gain * x[n - delay] *
                cf(std::polar(1.0, 2 * M_PI * f_hz * (double)n / fs));
}

// CAF cell: sum s[n] conj(x[n-tau]) e^{-j 2 pi f n/fs} over [a, b)
std::complex<double>
caf(const cvec& s, const cvec& x, int tau, double f_hz, double fs, size_t a, size_t b)
{
    std::complex<double> acc = 0;
    for (size_t n = a; n < b; n++)
        acc += std::complex<double>(s[n]) * std::conj(std::complex<double>(x[n - tau])) *
               std::polar(1.0, -2 * M_PI * f_hz * (double)n / fs);
    return acc;
}

struct scene {
    cvec ref, direct_clutter, noise, surv;
};

// reference at 0 dB, direct path at DNR 55 dB plus four static echoes within the taps
scene make_scene(size_t n, double fs, unsigned seed)
{
    scene sc;
    sc.ref = ofdm(n, 168, 150, 12, seed); // 14.9 kHz spacing at 2.5 MS/s
    sc.direct_clutter.assign(n, cf(0));
    add_path(sc.direct_clutter, sc.ref, 0, cf(1, 0));
    add_path(sc.direct_clutter, sc.ref, 2, cf(0.1f, 0.05f));
    add_path(sc.direct_clutter, sc.ref, 5, cf(-0.03f, 0.04f));
    add_path(sc.direct_clutter, sc.ref, 9, cf(0.01f, -0.02f));
    add_path(sc.direct_clutter, sc.ref, 14, cf(0.005f, 0.005f));
    const double pd = power(sc.direct_clutter, 0, n);
    sc.noise = noise(n, pd * std::pow(10.0, -55.0 / 10), seed + 100);
    sc.surv = sc.direct_clutter;
    for (size_t i = 0; i < n; i++)
        sc.surv[i] += sc.noise[i];
    (void)fs;
    return sc;
}

cvec run(multicit_kernel& k, const cvec& ref, const cvec& surv)
{
    std::vector<cvec> out;
    k.process_all(ref, { surv }, out);
    return out[0];
}

double depth_db(const scene& sc, const cvec& out, size_t a, size_t b)
{
    cvec resid(out.size());
    for (size_t i = 0; i < out.size(); i++)
        resid[i] = out[i] - sc.noise[i];
    return 10 * std::log10(power(sc.direct_clutter, a, b) / power(resid, a, b));
}

} // namespace

BOOST_AUTO_TEST_CASE(t1_ls_recovers_known_fir_exactly)
{
    const double fs = 1e6;
    const size_t n = 200000;
    cvec x = noise(n, 1.0, 1), s(n, cf(0));
    const cf h[6] = { { 0.9f, 0.1f }, { -0.3f, 0.2f }, { 0, 0 }, { 0.05f, -0.1f }, { 0.2f, 0 }, { 0, 0.01f } };
    for (int k = 0; k < 6; k++)
        add_path(s, x, k, h[k]);
    multicit_kernel k(fs, 1, 8, 0.01, 0, 0.0, 1);
    cvec out = run(k, x, s);
    std::vector<cf> w = k.last_weights(0);
    BOOST_REQUIRE_EQUAL(w.size(), 8u);
    for (int i = 0; i < 8; i++) {
        const cf want = i < 6 ? h[i] : cf(0);
        BOOST_CHECK_SMALL(std::abs(w[i] - want), 1e-4f);
    }
    // noise free: the output is the numerical floor everywhere (also at segment edges)
    const double res_db = 10 * std::log10(power(out, 0, n) / power(s, 0, n));
    BOOST_TEST_MESSAGE("exact FIR residual " << res_db << " dB");
    BOOST_CHECK_LT(res_db, -90.0);
    BOOST_CHECK_EQUAL(k.knots_skipped(), 0u);
}

BOOST_AUTO_TEST_CASE(t2_depth_on_lte_like_direct_path_and_clutter)
{
    const double fs = 2.5e6;
    const size_t n = 1000000; // 0.4 s
    scene sc = make_scene(n, fs, 7);
    // defaults of the block: K = 16, T_c = 0.1 s, loading 1e-6, decimation 8
    multicit_kernel k(fs, 1, 16, 0.1, 0, 1e-6, 8);
    cvec out = run(k, sc.ref, sc.surv);
    const double d = depth_db(sc, out, 0, n);
    const double inout =
        10 * std::log10(power(sc.surv, 0, n) / power(out, 0, n));
    BOOST_TEST_MESSAGE("depth " << d << " dB, in/out " << inout << " dB");
    BOOST_CHECK_GE(d, 70.0);       // docs/canceller.md: >= 70 dB, i.e. 15 dB below the noise
    BOOST_CHECK_GE(inout, 54.0);   // output is essentially the noise
    // short sub-CITs and full-rate estimation keep the documented depth
    multicit_kernel k1(fs, 1, 16, 0.025, 0, 1e-6, 1);
    cvec out1 = run(k1, sc.ref, sc.surv);
    BOOST_CHECK_GE(depth_db(sc, out1, 0, n), 70.0);
    // the loading bias: 1e-3 of the mean diagonal limits the depth to ~60 dB
    multicit_kernel k3(fs, 1, 16, 0.1, 0, 1e-3, 8);
    const double d3 = depth_db(sc, run(k3, sc.ref, sc.surv), 0, n);
    BOOST_CHECK_LT(d3, 66.0);
    BOOST_CHECK_GT(d3, 54.0);
}

BOOST_AUTO_TEST_CASE(t3_echo_at_40hz_survives_within_1db)
{
    const double fs = 2.5e6;
    const size_t n = 1250000; // 0.5 s CAF window
    scene sc = make_scene(n, fs, 11);
    cvec echo(n, cf(0));
    add_path(echo, sc.ref, 4, cf(3e-3f, 0), 40.0, fs); // -50 dB, delay inside the taps
    cvec surv = sc.surv;
    for (size_t i = 0; i < n; i++)
        surv[i] += echo[i];
    multicit_kernel k(fs, 1, 16, 0.1, 0, 1e-4, 1);
    cvec out = run(k, sc.ref, surv);
    const double before = std::norm(caf(echo, sc.ref, 4, 40.0, fs, 16, n));
    const double after = std::norm(caf(out, sc.ref, 4, 40.0, fs, 16, n));
    const double loss = 10 * std::log10(before / after);
    BOOST_TEST_MESSAGE("40 Hz echo loss " << loss << " dB");
    BOOST_CHECK_LT(std::abs(loss), 1.0);
    // and a 0.5 Hz echo (inside the notch) is removed
    cvec slow(n, cf(0));
    add_path(slow, sc.ref, 4, cf(3e-3f, 0), 0.5, fs);
    cvec surv2 = sc.surv;
    for (size_t i = 0; i < n; i++)
        surv2[i] += slow[i];
    multicit_kernel k2(fs, 1, 16, 0.1, 0, 1e-4, 1);
    cvec out2 = run(k2, sc.ref, surv2);
    const double loss2 = 10 * std::log10(std::norm(caf(slow, sc.ref, 4, 0.5, fs, 16, n)) /
                                         std::norm(caf(out2, sc.ref, 4, 0.5, fs, 16, n)));
    BOOST_TEST_MESSAGE("0.5 Hz echo loss " << loss2 << " dB");
    BOOST_CHECK_GT(loss2, 10.0);
}

BOOST_AUTO_TEST_CASE(t4_nan_and_zero_segments_do_not_poison_later_output)
{
    const double fs = 2.5e6;
    const size_t n = 1500000;
    scene sc = make_scene(n, fs, 21);
    cvec ref = sc.ref, surv = sc.surv;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i = 300000; i < 301000; i++) {
        surv[i] = cf(nan, 0);
        ref[i + 5000] = cf(std::numeric_limits<float>::infinity(), 0);
    }
    for (size_t i = 600000; i < 800000; i++)
        ref[i] = cf(0); // reference drop-out longer than a window
    for (size_t i = 1000000; i < 1000100; i++)
        surv[i] *= 1e30f; // burst that overflows the correlations
    multicit_kernel k(fs, 1, 16, 0.05, 0, 1e-4, 1);
    cvec out = run(k, ref, surv);
    BOOST_CHECK_GT(k.knots_skipped(), 0u);
    // non-finite output only where the surveillance input is non-finite or overflowed
    size_t nonfinite = 0;
    for (size_t i = 0; i < n; i++)
        if (!std::isfinite(out[i].real()) || !std::isfinite(out[i].imag()))
            nonfinite++;
    BOOST_TEST_MESSAGE("non-finite outputs " << nonfinite << ", skipped windows "
                                             << k.knots_skipped());
    BOOST_CHECK_LE(nonfinite, 1000u + 100u + 2 * 2048u);
    BOOST_CHECK_GE(depth_db(sc, out, 100000, 290000), 55.0);
    BOOST_CHECK_GE(depth_db(sc, out, 420000, 590000), 55.0);
    BOOST_CHECK_GE(depth_db(sc, out, 1200000, n), 55.0); // after the burst windows
}

BOOST_AUTO_TEST_CASE(t5_streaming_in_odd_chunks_matches_one_shot)
{
    // lead 3: the reference is read ahead of the surveillance, alignment must not change
    for (int lead : { 0, 3 }) {
        BOOST_TEST_CONTEXT("lead_taps " << lead)
        {
            const double fs = 1e6;
            const size_t n = 300000;
            scene sc = make_scene(n, fs, 5);
            multicit_kernel a(fs, 1, 12, 0.02, 1, 1e-4, 2, lead);
            cvec ref_out_a;
            cvec one = run(a, sc.ref, sc.surv);
            multicit_kernel b(fs, 1, 12, 0.02, 1, 1e-4, 2, lead);
            cvec got, got_ref;
            std::mt19937 g(3);
            std::uniform_int_distribution<int> len(1, 30000);
            // each push gets a fresh copy of just the samples the kernel may read, and the
            // previous copy is poisoned: a read outside the view, or of a stale view, shows
            const int64_t hist = (int64_t)b.history_samples();
            cvec ref_view, surv_view;
            size_t pos = 0;
            while (pos < n) {
                const size_t c = std::min<size_t>(len(g), n - pos);
                const int64_t first = std::max<int64_t>(0, (int64_t)pos - hist);
                std::fill(ref_view.begin(), ref_view.end(), cf(NAN, NAN));
                std::fill(surv_view.begin(), surv_view.end(), cf(NAN, NAN));
                ref_view.assign(sc.ref.begin() + first, sc.ref.begin() + pos + c);
                surv_view.assign(sc.surv.begin() + first, sc.surv.begin() + pos + c);
                const cf* sp = surv_view.data();
                const size_t took =
                    b.push(first, ref_view.data(), &sp, ref_view.size());
                BOOST_REQUIRE_EQUAL(took, c); // history large enough when popping each time
                pos += took;
                if (pos == n)
                    b.finish();
                const size_t av = b.available();
                cvec o(av), r(av);
                cf* op = o.data();
                b.pop(r.data(), &op, av);
                got.insert(got.end(), o.begin(), o.end());
                got_ref.insert(got_ref.end(), r.begin(), r.end());
            }
            BOOST_REQUIRE_EQUAL(got.size(), n); // nothing lost at the end of the stream
            BOOST_CHECK(got == one);
            BOOST_CHECK(got_ref == sc.ref); // reference passed through, aligned
        }
    }
}

BOOST_AUTO_TEST_CASE(t6_doppler_taps_cancel_slowly_moving_clutter)
{
    const double fs = 1e6, cit = 0.02; // Doppler copies at +-50 Hz
    const size_t n = 400000;
    scene sc = make_scene(n, fs, 9);
    cvec clutter(n, cf(0));
    add_path(clutter, sc.ref, 3, cf(0.05f, 0), 1.0 / cit, fs); // moving clutter at 1/T_c
    cvec surv = sc.surv;
    for (size_t i = 0; i < n; i++)
        surv[i] += clutter[i];
    multicit_kernel k0(fs, 1, 8, cit, 0, 1e-4, 1), k1(fs, 1, 8, cit, 1, 1e-4, 1);
    cvec o0 = run(k0, sc.ref, surv), o1 = run(k1, sc.ref, surv);
    auto left = [&](const cvec& o) {
        return 10 * std::log10(std::norm(caf(clutter, sc.ref, 3, 1 / cit, fs, 8, n)) /
                               std::norm(caf(o, sc.ref, 3, 1 / cit, fs, 8, n)));
    };
    BOOST_TEST_MESSAGE("50 Hz clutter suppression P=0 " << left(o0) << " dB, P=1 " << left(o1));
    BOOST_CHECK_LT(left(o0), 6.0);
    BOOST_CHECK_GT(left(o1), 30.0);
}

BOOST_AUTO_TEST_CASE(t7_invalid_parameters_throw_naming_the_parameter)
{
    auto expect = [](const std::string& name, std::function<void()> f) {
        try {
            f();
            BOOST_ERROR("no exception for " + name);
        } catch (const std::invalid_argument& e) {
            BOOST_CHECK_MESSAGE(std::string(e.what()).find(name) != std::string::npos,
                                e.what());
        }
    };
    expect("sample_rate_hz", [] { multicit_kernel(0.0, 1, 16, 0.1, 0, 1e-4, 1); });
    expect("sample_rate_hz", [] { multicit_kernel(-1.0, 1, 16, 0.1, 0, 1e-4, 1); });
    expect("num_surveillance", [] { multicit_kernel(1e6, 0, 16, 0.1, 0, 1e-4, 1); });
    expect("taps", [] { multicit_kernel(1e6, 1, 0, 0.1, 0, 1e-4, 1); });
    expect("cit_s", [] { multicit_kernel(1e6, 1, 16, 0.0, 0, 1e-4, 1); });
    expect("cit_s", [] { multicit_kernel(1e6, 1, 16, 10e-6, 0, 1e-4, 1); }); // 10 < 16 samples
    expect("doppler_taps", [] { multicit_kernel(1e6, 1, 16, 0.1, -1, 1e-4, 1); });
    expect("regularization", [] { multicit_kernel(1e6, 1, 16, 0.1, 0, -1.0, 1); });
    expect("estimation_decimation", [] { multicit_kernel(1e6, 1, 16, 0.1, 0, 1e-4, 0); });
    expect("lead_taps", [] { multicit_kernel(1e6, 1, 16, 0.1, 0, 1e-4, 1, -1); });
    expect("lead_taps", [] { multicit_kernel(1e6, 1, 16, 0.1, 0, 1e-4, 1, 4090); });
    // 70 samples span 4*16 but not 4*(16+4)
    multicit_kernel no_lead(1e6, 1, 16, 70e-6, 0, 1e-4, 1, 0);
    expect("cit_s", [] { multicit_kernel(1e6, 1, 16, 70e-6, 0, 1e-4, 1, 4); });
    multicit_kernel ok(1e6, 2, 16, 0.1, 1, 1e-4, 4);
    BOOST_CHECK_EQUAL(ok.segment_samples(), 100000);
    expect("regularization", [&] { ok.set_regularization(std::nan("")); });
}

namespace {

typedef std::complex<double> cdd;

// in-place radix-2 FFT (size a power of two), forward e^{-j..}; inverse unscaled. Tests only.
void fft(std::vector<cdd>& a, bool inverse)
{
    const size_t n = a.size();
    for (size_t i = 1, j = 0; i < n; i++) {
        size_t bit = n >> 1;
        for (; j & bit; bit >>= 1)
            j ^= bit;
        j ^= bit;
        if (i < j)
            std::swap(a[i], a[j]);
    }
    for (size_t len = 2; len <= n; len <<= 1) {
        const cdd wl = std::polar(1.0, (inverse ? 2 : -2) * M_PI / (double)len);
        for (size_t i = 0; i < n; i += len) {
            cdd w = 1.0;
            for (size_t k = 0; k < len / 2; k++) {
                const cdd u = a[i + k], v = a[i + k + len / 2] * w;
                a[i + k] = u + v;
                a[i + k + len / 2] = u - v;
                w *= wl;
            }
        }
    }
}

// LTE 3 MHz numerology at 3.84 MS/s: 180 QPSK subcarriers of a 256 grid (70 % of fs, DC
// unused), normal CP of 18; then band-limited to the occupied band (a transmit filter: an
// exact fractional delay of the samples needs a band-limited signal). Returns the spectrum
// of the whole record (n a power of two).
std::vector<cdd> lte_like_spectrum(size_t n, unsigned seed)
{
    const int nfft = 256, used = 180, ncp = 18;
    std::mt19937 g(seed);
    std::uniform_int_distribution<int> bit(0, 1);
    std::vector<cdd> x;
    x.reserve(n + nfft + ncp);
    while (x.size() < n) {
        std::vector<cdd> X(nfft, 0.0);
        for (int i = 0; i < used; i++) {
            int k = i - used / 2;
            if (k >= 0)
                k++;
            X[(k + nfft) % nfft] = cdd(bit(g) ? 1 : -1, bit(g) ? 1 : -1) / std::sqrt(2.0 * used);
        }
        fft(X, true);
        x.insert(x.end(), X.end() - ncp, X.end());
        x.insert(x.end(), X.begin(), X.end());
    }
    x.resize(n);
    fft(x, false);
    const double edge = (used / 2 + 2) / (double)nfft; // occupied band + 2 subcarriers
    for (size_t i = 0; i < n; i++) {
        const double f = (i < n / 2 ? (double)i : (double)i - (double)n) / (double)n;
        if (std::abs(f) > edge)
            x[i] = 0.0;
    }
    return x;
}

// time signal of spectrum X delayed by d samples (d < 0: a lead): X e^{-j 2 pi f d}; the
// central half of the record, far from the circular wrap of the delay's slow sinc tails
cvec delayed_bandlimited(const std::vector<cdd>& X, double d, cdd gain)
{
    const size_t n = X.size();
    std::vector<cdd> y(n);
    for (size_t i = 0; i < n; i++) {
        const double f = (i < n / 2 ? (double)i : (double)i - (double)n) / (double)n;
        y[i] = X[i] * std::polar(1.0, -2 * M_PI * f * d) * gain / (double)n;
    }
    fft(y, true);
    cvec out(n / 2);
    for (size_t i = 0; i < n / 2; i++)
        out[i] = cf(y[i + n / 4]);
    return out;
}

// 10 log10(P(out) / P(noise)) over [a, b): 0 dB = the output is the noise floor
double excess_db(const cvec& out, const cvec& nz, size_t a, size_t b)
{
    return 10 * std::log10(power(out, a, b) / power(nz, a, b));
}

} // namespace

BOOST_AUTO_TEST_CASE(t8_lead_taps_cancel_a_surveillance_that_leads_the_reference)
{
    const double fs = 3.84e6, cit = 0.05;
    const size_t n = 1 << 19; // 0.137 s
    const size_t a = 2000, b = n - 2000; // whole record but the unknown taps at its edges
    const std::vector<cdd> X = lte_like_spectrum(2 * n, 11);
    const cvec ref = delayed_bandlimited(X, 0.0, 1.0);
    // direct path leading by 0.4 samples, a static echo at 5.3 samples, 55 dB above the noise
    cvec interf = delayed_bandlimited(X, -0.4, 1.0);
    const cvec echo = delayed_bandlimited(X, 5.3, cdd(0.08, -0.05));
    for (size_t i = 0; i < n; i++)
        interf[i] += echo[i];
    const cvec nz = noise(n, power(interf, 0, n) * std::pow(10.0, -55.0 / 10), 12);
    cvec surv(n);
    for (size_t i = 0; i < n; i++)
        surv[i] = interf[i] + nz[i];

    multicit_kernel causal(fs, 1, 16, cit, 0, 1e-6, 8, 0);
    multicit_kernel lead(fs, 1, 16, cit, 0, 1e-6, 8, 4); // the block's default lead_taps
    BOOST_CHECK_EQUAL(lead.lead_taps(), 4);
    BOOST_CHECK_EQUAL(lead.taps(), 16);
    BOOST_CHECK_EQUAL(lead.latency_samples(), causal.latency_samples() + 4);
    const cvec o0 = run(causal, ref, surv), o4 = run(lead, ref, surv);
    BOOST_REQUIRE_EQUAL(o4.size(), n);
    const double e0 = excess_db(o0, nz, a, b), e4 = excess_db(o4, nz, a, b);
    BOOST_TEST_MESSAGE("fractional lead 0.4: output above the noise floor, lead_taps 0: "
                       << e0 << " dB, lead_taps 4: " << e4 << " dB");
    BOOST_CHECK_GT(e0, 10.0); // measured 27.3 dB: causal taps cannot follow a lead
    BOOST_CHECK_LT(std::abs(e4), 1.0); // measured 0.25 dB (loading + decimation on a band-limited x)

    // a pure lead of 2 whole samples (cable/trigger offset): s[n] = x[n+2]
    cvec s2(n, cf(0));
    for (size_t i = 0; i + 2 < n; i++)
        s2[i] = ref[i + 2] + nz[i];
    multicit_kernel causal2(fs, 1, 16, cit, 0, 1e-6, 8, 0);
    multicit_kernel lead2(fs, 1, 16, cit, 0, 1e-6, 8, 4);
    const cvec p0 = run(causal2, ref, s2), p4 = run(lead2, ref, s2);
    const double f0 = excess_db(p0, nz, a, b), f4 = excess_db(p4, nz, a, b);
    BOOST_TEST_MESSAGE("integer lead 2: lead_taps 0: " << f0 << " dB, lead_taps 4: " << f4
                                                       << " dB above the noise floor");
    BOOST_CHECK_GT(f0, 40.0); // uncancelled: ~55 dB
    BOOST_CHECK_LT(std::abs(f4), 1.0);
    // the last 2 outputs lack x[n+2] (zeros after the end): cancelled as far as known, finite
    for (size_t i = n - 8; i < n; i++)
        BOOST_CHECK(std::isfinite(p4[i].real()) && std::isfinite(p4[i].imag()));
}

// three samples, fewer than the lead: negative indices and the end-of-stream zero padding;
// nothing lost, aligned, the passthrough as given and the echo (s a multiple of x) removed
template <typename T>
void short_stream(multicit_kernel& k, const T* x, const T* s, const cf* passthrough)
{
    const T* sp = s;
    BOOST_REQUIRE_EQUAL(k.push(0, x, &sp, 3), 3u);
    BOOST_CHECK_EQUAL(k.available(), 0u);
    k.finish();
    BOOST_REQUIRE_EQUAL(k.available(), 3u);
    cf r[3], o[3];
    cf* op = o;
    k.pop(r, &op, 3);
    for (int i = 0; i < 3; i++) {
        BOOST_CHECK(r[i] == passthrough[i]);
        BOOST_CHECK_SMALL(std::abs(o[i]), 1e-3f);
    }
}

BOOST_AUTO_TEST_CASE(t9_lead_taps_stream_shorter_than_the_lead)
{
    multicit_kernel k(1e6, 1, 4, 0.001, 0, 1e-6, 1, 4);
    const cf x[3] = { { 1, 0 }, { 0, 1 }, { -1, 0 } }, s[3] = { { 2, 0 }, { 0, 2 }, { -2, 0 } };
    short_stream(k, x, s, x);
}

BOOST_AUTO_TEST_CASE(t10_int16_input_reads_as_value_over_32768)
{
    // t9's stream in int16 (x * 16384): the passthrough is x / 2 exactly; a float push into
    // the int16 stream is refused
    multicit_kernel k(1e6, 1, 4, 0.001, 0, 1e-6, 1, 4);
    typedef multicit_kernel::cshort cs;
    const cs x[3] = { { 16384, 0 }, { 0, 16384 }, { -16384, 0 } };
    const cs s[3] = { { 32000, 0 }, { 0, 32000 }, { -32000, 0 } };
    const cf half[3] = { { 0.5f, 0 }, { 0, 0.5f }, { -0.5f, 0 } };
    short_stream(k, x, s, half);
    const cf xf[3] = {}, *xfp = xf;
    BOOST_CHECK_EXCEPTION(k.push(0, xf, &xfp, 3), std::logic_error, [](const std::logic_error& e) {
        return std::string(e.what()).find("input type") != std::string::npos;
    });
}

namespace {
// four elements with known complex gains see the direct path at `delay` samples (integer or
// fractional) and a static clutter path at delay + 7.3 with other per-element coefficients
// (another direction), 50 dB above independent per-element noise
struct array_case {
    std::vector<multicit_kernel::direct_path_estimate> est;
    std::vector<cf> gain;
};

array_case direct_path_case(double delay, unsigned seed, double clutter_scale)
{
    const double fs = 3.84e6, cit = 0.05;
    const size_t n = 1 << 19; // 0.137 s: sub-CITs 0 .. 2
    const int M = 4;
    const std::vector<cdd> X = lte_like_spectrum(2 * n, seed);
    const cvec ref = delayed_bandlimited(X, 0.0, 1.0);
    array_case c;
    c.gain = { cf(0.8f, 0.3f), cf(-0.5f, 0.7f), cf(0.1f, -1.1f), cf(-0.9f, -0.2f) };
    const std::vector<cf> clutter = { cf(0.05f, 0.02f), cf(-0.02f, 0.05f), cf(0.05f, -0.02f),
                                      cf(0.02f, 0.05f) };
    std::vector<cvec> surv(M);
    for (int m = 0; m < M; m++) {
        surv[m] = delayed_bandlimited(X, delay, cdd(c.gain[m]));
        const cvec cl = delayed_bandlimited(X, delay + 7.3, clutter_scale * cdd(clutter[m]));
        const cvec nz = noise(n, power(surv[m], 0, n) * 1e-5, seed + 10 + m);
        for (size_t i = 0; i < n; i++)
            surv[m][i] += cl[i] + nz[i];
    }
    multicit_kernel k(fs, M, 16, cit, 0, 1e-6, 8, 4);
    std::vector<cvec> out;
    k.process_all(ref, surv, out);
    c.est = k.take_direct_path_estimates();
    BOOST_CHECK(k.take_direct_path_estimates().empty()); // taken once
    return c;
}
} // namespace

BOOST_AUTO_TEST_CASE(t11_direct_path_coefficients_of_every_element)
{
    // integer, fractional and leading direct path; without and with the clutter path
    for (double clutter : { 0.0, 1.0 })
        for (double delay : { 3.0, 3.4, -0.5 }) {
            const array_case c = direct_path_case(delay, 21, clutter);
            BOOST_REQUIRE_GE(c.est.size(), 2u);
            double worst_ratio = 0, worst_z = 0, worst_misfit = 0;
            for (const auto& e : c.est) {
                BOOST_CHECK_EQUAL(e.centre_sample,
                                  (2 * e.segment + 1) * (int64_t)(0.05 * 3.84e6 / 2));
                BOOST_REQUIRE_EQUAL(e.coefficients.size(), 4u);
                BOOST_CHECK_LE(std::abs(e.lag_samples - delay), 0.51); // the nearest tap
                BOOST_CHECK_SMALL(e.delay_samples - delay, 0.25);
                for (int m = 0; m < 4; m++) {
                    // relative to element 0: the common factor (the delay profile's value
                    // at the dominant tap, which depends on the fraction) cancels
                    const cf r = e.coefficients[m] / e.coefficients[0];
                    const cf t = c.gain[m] / c.gain[0];
                    worst_ratio = std::max(worst_ratio, (double)std::abs(r - t) / std::abs(t));
                    worst_z = std::max(worst_z,
                                       (double)e.std_error[m] / std::abs(e.coefficients[m]));
                    worst_misfit = std::max(worst_misfit, (double)e.misfit[m]);
                }
            }
            BOOST_TEST_MESSAGE("direct path at " << delay << " samples, clutter " << clutter
                                                 << ": worst relative error of b_m/b_0 "
                                                 << worst_ratio << ", worst std_error/|b| "
                                                 << worst_z << ", worst misfit "
                                                 << worst_misfit);
            // 50 dB over ~24k estimation rows per filter: std_error/|b| ~ 5e-5 (measured)
            BOOST_CHECK_GT(worst_z, 1e-5);
            BOOST_CHECK_LT(worst_z, 2e-4);
            if (clutter == 0.0) // noise only: the error is what std_error says (1.4e-4 max)
                BOOST_CHECK_LT(worst_ratio, 4 * worst_z);
            else // clutter 25 dB below, 7.3 samples away: its tails leak (measured 2.6e-3)
                BOOST_CHECK_LT(worst_ratio, 5e-3);
            BOOST_CHECK_LT(worst_misfit, 0.01);
        }
}
