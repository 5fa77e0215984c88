/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 *
 */
#include "pydoc_macros.h"
#define D(...) DOC(gr, bistatic, __VA_ARGS__)
/*
  This file contains placeholders for docstrings for the Python bindings.
  Do not edit! These were automatically extracted during the binding process
  and will be overwritten during the build process
 */


static const char* __doc_gr_bistatic_caf_detector = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_caf_detector = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_make = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_set_gamma = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_gamma = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_set_min_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_min_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_doppler_bins = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_decimated_rate_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_group_delay_s = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_window_s = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_hop_s = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_max_doppler_hz = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_delay_bins = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_cfar_cells = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_guard_cells = R"doc()doc";


static const char* __doc_gr_bistatic_caf_detector_censor_cells = R"doc()doc";
