/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Throughput of the plain C++ kernels, without GNU Radio around them: what the blocks cost
// per sample before any scheduling, buffers or sources. Built as BUILD/lib/bench_kernels
// (not installed):
//   bench_kernels canceller|canceller-sc16|detector [M] [seconds]   (taskset -c 0: one core)
// The input is 64 Ki samples of noise-like reference and surveillance (direct path + one
// static path), cycled. The detector reads it in place (it stays in the caches, as a GNU
// Radio input buffer does); the canceller reads its 0.5 s look-ahead from the caller's
// memory, so it gets the whole run laid out in memory (tiled before the clock starts; cold
// like the look-ahead in a GNU Radio buffer with history); canceller-sc16 gives it the same
// samples as complex int16 (the replay of ci16 recordings). Parameters are the blocks'
// defaults. Best of three runs; constructors are not timed.

#include "caf_kernel.h"
#include "multicit_kernel.h"
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace {
typedef std::complex<float> cf;
typedef gr::bistatic::multicit_kernel::cshort cs;
double now_s()
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// the whole run through a canceller with the blocks' defaults, pushed in chunks as a block
// would; x and s hold all `total` samples
template <typename T>
double run_canceller(double fs, const std::vector<T>& x, const std::vector<std::vector<T>>& s,
                     size_t total, size_t chunk)
{
    const int M = (int)s.size();
    gr::bistatic::multicit_kernel k(fs, M, 16, 0.25, 0, 1e-6, 8, 4);
    std::vector<const T*> in(M);
    for (int m = 0; m < M; m++)
        in[m] = s[m].data();
    std::vector<std::vector<cf>> out(M, std::vector<cf>(4 * chunk));
    std::vector<cf> ref_out(4 * chunk);
    std::vector<cf*> op(M);
    for (int m = 0; m < M; m++)
        op[m] = out[m].data();
    const double t0 = now_s();
    for (size_t done = 0; done < total;) {
        done += k.push(0, x.data(), in.data(), std::min(total, done + chunk));
        for (size_t a; (a = std::min(k.available(), 4 * chunk)) > 0;)
            k.pop(ref_out.data(), op.data(), a);
    }
    return now_s() - t0;
}

template <typename T>
std::vector<T> tiled(const std::vector<cf>& v, size_t total, float scale)
{
    std::vector<T> t(total);
    for (size_t i = 0; i < total; i++) {
        const cf c = v[i % v.size()] * scale;
        t[i] = T(c.real(), c.imag());
    }
    return t;
}
} // namespace

int main(int argc, char** argv)
{
    const std::string what = argc > 1 ? argv[1] : "";
    const int M = argc > 2 ? std::atoi(argv[2]) : 1;
    const double seconds = argc > 3 ? std::atof(argv[3]) : 10.0;
    if ((what != "canceller" && what != "canceller-sc16" && what != "detector") || M < 1 ||
        !(seconds > 0)) {
        std::fprintf(stderr,
                     "usage: bench_kernels canceller|canceller-sc16|detector [M >= 1] "
                     "[seconds > 0]\n");
        return 2;
    }
    const double fs = 2.5e6;
    const size_t n = 1 << 16, chunk = 8192;
    std::mt19937 rng(1);
    std::normal_distribution<float> g;
    std::vector<cf> x(n);
    std::vector<std::vector<cf>> s(M, std::vector<cf>(n));
    for (auto& v : x)
        v = cf(g(rng), g(rng)) * 300.0f;
    for (int m = 0; m < M; m++)
        for (size_t i = 0; i < n; i++)
            s[m][i] = x[i] + (i ? x[i - 1] * 0.2f : cf(0)) + cf(g(rng), g(rng));
    const size_t total = (size_t)(seconds * fs);
    std::vector<const cf*> in(M);
    std::vector<cf> xt;
    std::vector<std::vector<cf>> st;
    std::vector<cs> xq;
    std::vector<std::vector<cs>> sq;
    double best = 1e30;
    for (int run = 0; run < 3; run++) {
        double dt;
        if (what == "canceller") {
            if (run == 0) {
                xt = tiled<cf>(x, total, 1.0f);
                for (auto& v : s)
                    st.push_back(tiled<cf>(v, total, 1.0f));
            }
            dt = run_canceller(fs, xt, st, total, chunk);
        } else if (what == "canceller-sc16") {
            if (run == 0) { // |x| ~ 300: int16 with the same numbers
                xq = tiled<cs>(x, total, 1.0f);
                for (auto& v : s)
                    sq.push_back(tiled<cs>(v, total, 1.0f));
            }
            dt = run_canceller(fs, xq, sq, total, chunk);
        } else {
            gr::bistatic::caf_kernel k(fs, M, 0.5, 0.05, 200.0, 4);
            size_t hops = 0;
            const double t0 = now_s();
            for (size_t done = 0; done < total; done += chunk) {
                const size_t off = done % (n - chunk);
                for (int m = 0; m < M; m++)
                    in[m] = s[m].data() + off;
                k.process(x.data() + off, in.data(), chunk,
                          [&](const gr::bistatic::caf_kernel&) { hops++; });
            }
            dt = now_s() - t0;
            if (hops == 0)
                return 1;
        }
        best = std::min(best, dt);
    }
    std::printf("%s M=%d: %.2f ns/sample, %.1f MS/s, %.1fx real time at 2.5 MS/s\n",
                what.c_str(),
                M,
                best / total * 1e9,
                total / best / 1e6,
                seconds / best);
    return 0;
}
