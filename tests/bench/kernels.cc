/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

// Throughput of the plain C++ kernels, without GNU Radio around them: what the blocks cost
// per sample before any scheduling, buffers or sources. Built as BUILD/lib/bench_kernels
// (not installed):
//   bench_kernels canceller|detector [M] [seconds]      (taskset -c 0 for one core)
// The input is 64 Ki samples of noise-like reference and surveillance (direct path + one
// static path), cycled. The detector reads it in place (it stays in the caches, as a GNU
// Radio input buffer does); the canceller reads its 0.5 s look-ahead from the caller's
// memory, so it gets the whole run laid out in memory (tiled before the clock starts; cold
// like the look-ahead in a GNU Radio buffer with history). Parameters are the blocks'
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
double now_s()
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}
} // namespace

int main(int argc, char** argv)
{
    const std::string what = argc > 1 ? argv[1] : "";
    const int M = argc > 2 ? std::atoi(argv[2]) : 1;
    const double seconds = argc > 3 ? std::atof(argv[3]) : 10.0;
    if ((what != "canceller" && what != "detector") || M < 1 || !(seconds > 0)) {
        std::fprintf(stderr, "usage: bench_kernels canceller|detector [M >= 1] [seconds > 0]\n");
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
    double best = 1e30;
    for (int run = 0; run < 3; run++) {
        double dt;
        if (what == "canceller") {
            gr::bistatic::multicit_kernel k(fs, M, 16, 0.25, 0, 1e-6, 8, 4);
            if (run == 0) {
                auto tile = [&](std::vector<cf>& v) {
                    v.resize(total);
                    for (size_t i = n; i < total; i++)
                        v[i] = v[i % n];
                };
                tile(x);
                for (auto& v : s)
                    tile(v);
                for (int m = 0; m < M; m++)
                    in[m] = s[m].data();
            }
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
            dt = now_s() - t0;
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
