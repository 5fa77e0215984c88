/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "caf_moments.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define BISTATIC_HAVE_AVX2_PATH 1
#endif

namespace gr {
namespace bistatic {

// Multiversioned for the vector units GCC can target on x86-64 (picked at load time).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define BISTATIC_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define BISTATIC_SIMD_CLONES
#endif

BISTATIC_SIMD_CLONES
void caf_moments_portable(const gr_complex* s,
                          const gr_complex* r,
                          const gr_complex* /* r_swapped */,
                          int d1,
                          size_t nblocks,
                          gr_complex* out)
{
    const float* sf = reinterpret_cast<const float*>(s);
    const float* rf = reinterpret_cast<const float*>(r);
    for (size_t b = 0; b < nblocks; b++) {
        const float* sb = sf + 2 * b * d1;
        const float* rb = rf + 2 * b * d1;
        float s0r = 0, s0i = 0, t0r = 0, t0i = 0, s1r = 0, s1i = 0, t1r = 0, t1i = 0;
        float s2r = 0, s2i = 0, t2r = 0, t2i = 0, s3r = 0, s3i = 0, t3r = 0, t3i = 0;
#pragma omp simd reduction(+ : s0r, s0i, t0r, t0i, s1r, s1i, t1r, t1i, s2r, s2i, t2r, t2i, \
                               s3r, s3i, t3r, t3i)
        for (int i = 0; i < d1; i++) {
            const float a = sb[2 * i], q = sb[2 * i + 1], fi = (float)i;
            float c = rb[2 * i + 6], d = rb[2 * i + 7];
            float zr = a * c + q * d, zi = q * c - a * d;
            s0r += zr, s0i += zi, t0r += fi * zr, t0i += fi * zi;
            c = rb[2 * i + 4], d = rb[2 * i + 5];
            zr = a * c + q * d, zi = q * c - a * d;
            s1r += zr, s1i += zi, t1r += fi * zr, t1i += fi * zi;
            c = rb[2 * i + 2], d = rb[2 * i + 3];
            zr = a * c + q * d, zi = q * c - a * d;
            s2r += zr, s2i += zi, t2r += fi * zr, t2i += fi * zi;
            c = rb[2 * i], d = rb[2 * i + 1];
            zr = a * c + q * d, zi = q * c - a * d;
            s3r += zr, s3i += zi, t3r += fi * zr, t3i += fi * zi;
        }
        gr_complex* o = out + 8 * b;
        o[0] = { s0r, s0i }, o[1] = { t0r, t0i }, o[2] = { s1r, s1i }, o[3] = { t1r, t1i };
        o[4] = { s2r, s2i }, o[5] = { t2r, t2i }, o[6] = { s3r, s3i }, o[7] = { t3r, t3i };
    }
}

#ifdef BISTATIC_HAVE_AVX2_PATH
// One sample per step: r[n-3..n] is one unaligned 256-bit load whose four complex lanes are
// the delays 3, 2, 1, 0; the same load of r_swapped gives them with re/im exchanged, and the
// real and imaginary parts of s[n] are broadcast from memory. z = s conj(x) per lane:
// (a c + q d, q c - a d) = fmsubadd(q, swap(x), a x). No shuffles: swapping and duplicating
// in registers took 3-4 shuffle-port operations per sample and bound the kernel (perf).
__attribute__((target("avx2,fma"))) static inline __m256 product(const float* sn,
                                                                  const gr_complex* rn,
                                                                  const gr_complex* rsn)
{
    const __m256 x = _mm256_loadu_ps(reinterpret_cast<const float*>(rn));
    const __m256 xs = _mm256_loadu_ps(reinterpret_cast<const float*>(rsn));
    const __m256 a = _mm256_broadcast_ss(sn), q = _mm256_broadcast_ss(sn + 1);
    return _mm256_fmsubadd_ps(q, xs, _mm256_mul_ps(a, x));
}

__attribute__((target("avx2,fma"))) static void caf_moments_avx2(const gr_complex* s,
                                                                 const gr_complex* r,
                                                                 const gr_complex* r_swapped,
                                                                 int d1,
                                                                 size_t nblocks,
                                                                 gr_complex* out)
{
    const __m256 two = _mm256_set1_ps(2.0f);
    for (size_t b = 0; b < nblocks; b++) {
        const float* sb = reinterpret_cast<const float*>(s + b * d1);
        const gr_complex* rb = r + b * d1;
        const gr_complex* rsb = r_swapped + b * d1;
        // two accumulator sets (even, odd samples) hide the FMA latency; both weigh by the
        // even index i, the odd set's missing 1 * z is its S, added at the end
        __m256 S0 = _mm256_setzero_ps(), T0 = S0, S1 = S0, T1 = S0, idx = S0;
        int i = 0;
        for (; i + 1 < d1; i += 2) {
            const __m256 z0 = product(sb + 2 * i, rb + i, rsb + i);
            const __m256 z1 = product(sb + 2 * i + 2, rb + i + 1, rsb + i + 1);
            S0 = _mm256_add_ps(S0, z0);
            T0 = _mm256_fmadd_ps(idx, z0, T0);
            S1 = _mm256_add_ps(S1, z1);
            T1 = _mm256_fmadd_ps(idx, z1, T1);
            idx = _mm256_add_ps(idx, two);
        }
        if (i < d1) {
            const __m256 z0 = product(sb + 2 * i, rb + i, rsb + i);
            S0 = _mm256_add_ps(S0, z0);
            T0 = _mm256_fmadd_ps(idx, z0, T0);
        }
        alignas(32) gr_complex sv[4], tv[4];
        _mm256_store_ps(reinterpret_cast<float*>(sv), _mm256_add_ps(S0, S1));
        _mm256_store_ps(reinterpret_cast<float*>(tv),
                        _mm256_add_ps(_mm256_add_ps(T0, T1), S1));
        gr_complex* o = out + 8 * b;
        for (int g = 0; g < 4; g++) { // lane k holds delay 3 - k
            o[2 * g] = sv[3 - g];
            o[2 * g + 1] = tv[3 - g];
        }
    }
}
#endif

caf_moments_fn caf_moments_best()
{
#ifdef BISTATIC_HAVE_AVX2_PATH
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
        return caf_moments_avx2;
#endif
    return caf_moments_portable;
}

} // namespace bistatic
} // namespace gr
