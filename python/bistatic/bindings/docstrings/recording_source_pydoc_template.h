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


static const char* __doc_gr_bistatic_recording_source = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_recording_source = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_make = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_samples_played = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_nonfinite_samples = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_first_nonfinite_sample = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_set_start_time = R"doc()doc";
