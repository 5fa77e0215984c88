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


 static const char *__doc_gr_bistatic_multicit_canceller = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_multicit_canceller = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_make = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_set_regularization = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_regularization = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_sample_rate_hz = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_num_surveillance = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_taps = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_lead_taps = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_cit_s = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_doppler_taps = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_estimation_decimation = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_input_type = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_segment_samples = R"doc()doc";


 static const char *__doc_gr_bistatic_multicit_canceller_latency_samples = R"doc()doc";
