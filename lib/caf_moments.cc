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
void caf_moments_portable(
    const gr_complex* s, const gr_complex* r, int d1, size_t nblocks, gr_complex* out)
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
// the delays 3, 2, 1, 0; s[n] is broadcast. z = s conj(x) per lane: (a c + q d, q c - a d)
// = fmsubadd(q, swap(x), a x). Two accumulator sets (even, odd samples) hide FMA latency.
__attribute__((target("avx2,fma"))) static inline __m256 product(const gr_complex* sn,
                                                                  const gr_complex* rn)
{
    const __m256 x = _mm256_loadu_ps(reinterpret_cast<const float*>(rn));
    const __m256 sv =
        _mm256_castpd_ps(_mm256_broadcast_sd(reinterpret_cast<const double*>(sn)));
    const __m256 a = _mm256_moveldup_ps(sv), q = _mm256_movehdup_ps(sv);
    const __m256 xs = _mm256_permute_ps(x, 0xB1);
    return _mm256_fmsubadd_ps(q, xs, _mm256_mul_ps(a, x));
}

__attribute__((target("avx2,fma"))) static void caf_moments_avx2(
    const gr_complex* s, const gr_complex* r, int d1, size_t nblocks, gr_complex* out)
{
    for (size_t b = 0; b < nblocks; b++) {
        const gr_complex* sb = s + b * d1;
        const gr_complex* rb = r + b * d1;
        __m256 S0 = _mm256_setzero_ps(), T0 = S0, S1 = S0, T1 = S0;
        int i = 0;
        for (; i + 1 < d1; i += 2) {
            const __m256 z0 = product(sb + i, rb + i), z1 = product(sb + i + 1, rb + i + 1);
            S0 = _mm256_add_ps(S0, z0);
            T0 = _mm256_fmadd_ps(_mm256_set1_ps((float)i), z0, T0);
            S1 = _mm256_add_ps(S1, z1);
            T1 = _mm256_fmadd_ps(_mm256_set1_ps((float)(i + 1)), z1, T1);
        }
        if (i < d1) {
            const __m256 z0 = product(sb + i, rb + i);
            S0 = _mm256_add_ps(S0, z0);
            T0 = _mm256_fmadd_ps(_mm256_set1_ps((float)i), z0, T0);
        }
        alignas(32) gr_complex sv[4], tv[4];
        _mm256_store_ps(reinterpret_cast<float*>(sv), _mm256_add_ps(S0, S1));
        _mm256_store_ps(reinterpret_cast<float*>(tv), _mm256_add_ps(T0, T1));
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
