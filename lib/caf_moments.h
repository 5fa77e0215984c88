/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_MOMENTS_H
#define INCLUDED_BISTATIC_CAF_MOMENTS_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/gr_complex.h>
#include <cstddef>

namespace gr {
namespace bistatic {

/*!
 * Stage-1 moments of the CAF products of one surveillance element with four consecutive
 * delays, z_g[n] = s[n] conj(r[n - g]), g = 0..3, per block of d1 samples:
 * S = sum z, T = sum i z (i = 0..d1-1). The CIC-2 (triangle) output of block b is then
 * (T_{b-1} + S_{b-1} + (d1-1) S_b - T_b) / d1^2, so the products are never stored.
 * s: nblocks * d1 samples; r points at the sample of delay 3 (r[i + 3 - g] is r[n - g]);
 * r_swapped: the same samples with real and imaginary parts exchanged (the caller makes it
 * once for all elements; the AVX2 kernel then needs no shuffles);
 * out: [block][g] pairs (S, T), 8 values per block.
 */
typedef void (*caf_moments_fn)(const gr_complex* s,
                               const gr_complex* r,
                               const gr_complex* r_swapped,
                               int d1,
                               size_t nblocks,
                               gr_complex* out);

//! plain C++ (vectorised by the compiler over the samples of a block; r_swapped unused)
BISTATIC_API void caf_moments_portable(const gr_complex* s,
                                       const gr_complex* r,
                                       const gr_complex* r_swapped,
                                       int d1,
                                       size_t nblocks,
                                       gr_complex* out);

//! the fastest implementation this CPU runs: the four delays as the lanes of one AVX
//! register (no per-block horizontal sums) where AVX2 + FMA exist, else the portable one
BISTATIC_API caf_moments_fn caf_moments_best();

} // namespace bistatic
} // namespace gr

#endif
