/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 *
 */
#include "pydoc_macros.h"
#define D(...) DOC(gr, bistatic, __VA_ARGS__)
/*
  Docstrings of the Python bindings, filled from the header's Doxygen by
  docs/doxygen/update_pydoc.py (see README.md): do not edit by hand.
 */


static const char* __doc_gr_bistatic_echo_synth = R"doc(Per-sample synthesis of one scatterer's echo on every element of a ULA (the simulator's inner loop, python/bistatic/scene.py ReceiverSynth; its numpy version there is the reference).

For sample i of a chunk (time t_i = t0_s + i / sample_rate_hz): b(i) = sum_j taps[j] x[i + L - 1 - j] + dd(i) sum_j dtaps[j] x[i + L - 1 - j] (a windowed-sinc fractional delay and its first-order correction), dd(i) = rel(i) dd_scale + dd_offset, s(i) = b(i) exp(j rel(i)) c0 g_rot(t_i), out[m][i] += gain[m] s(i) exp(j m psi_scale cos(t_i)), where rel (the echo's phase relative to c0, rad), cos (cosine of the echo's angle from the array axis) and g_rot (the rotors' complex modulation) are linearly interpolated in time from coarse grids, as numpy.interp does. Holds no Python state: the binding runs it without the GIL.)doc";


static const char* __doc_gr_bistatic_echo_synth_echo_synth = R"doc(

Args:
    num_taps : L, the length of taps and dtaps; the input holds L - 1 samples of history before the chunk's first sample
    num_elements : M, the rows of the output (the surveillance elements)
    sample_rate_hz : the site's true sample rate (the echo's time axis))doc";


static const char* __doc_gr_bistatic_echo_synth_add = R"doc(Adds the echo of n samples to out (M rows of n, row-major).

Args:
    x : input, n + L - 1 samples (history first)
    n : samples in the chunk
    taps : the delay interpolator (L)
    dtaps : its first-order correction (L), or nullptr
    t0_s : time of the chunk's first sample
    grid_t_s, rel_rad, cos_axis : the geometry grid (num_grid increasing times; cos_axis may be nullptr when M = 1)
    dd_scale, dd_offset : dd(i) = rel(i) dd_scale + dd_offset (samples)
    c0 : the chunk's complex amplitude
    rotor_t_s, rotor_gain : the rotor modulation grid (num_rotor points; nullptr: none)
    psi_scale : element phase per unit cos (rad)
    gain : per-element complex gains (M), or nullptr (ideal)
    out : M x n, added to)doc";


static const char* __doc_gr_bistatic_echo_synth_num_taps = R"doc()doc";


static const char* __doc_gr_bistatic_echo_synth_num_elements = R"doc()doc";


static const char* __doc_gr_bistatic_echo_synth_sample_rate_hz = R"doc()doc";
