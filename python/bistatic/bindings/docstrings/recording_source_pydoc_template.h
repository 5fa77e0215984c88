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


static const char* __doc_gr_bistatic_recording_source = R"doc(Streams an interleaved multi-channel recording (the data file of a SigMF recording) as num_channels complex outputs.

The file holds num_samples frames of num_channels complex samples, each cf32_le (ci16 = false) or ci16_le (ci16 = true, scaled by 1/32768). Output c is channel c, complex float, or for a ci16 file with output_type "sc16" the complex int16 samples as they are (half the bytes: for the multi-CIT canceller's sc16 input). Without repeat the last item of every output carries the tag "eos" (PMT_T) and the block then finishes; with repeat the file loops forever. The metadata is read and checked by the Python sigmf_source, which wraps this block.

Constructor Specific Documentation:



Args:
    data_path : the data file
    num_channels : interleaved channels per frame (>= 1)
    ci16 : true: ci16_le samples, false: cf32_le
    num_samples : frames to play (<= the frames in the file)
    repeat : loop forever instead of ending with "eos"
    output_type : "fc32" or "sc16" (ci16 files only))doc";


static const char* __doc_gr_bistatic_recording_source_recording_source = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_make = R"doc(Streams an interleaved multi-channel recording (the data file of a SigMF recording) as num_channels complex outputs.

The file holds num_samples frames of num_channels complex samples, each cf32_le (ci16 = false) or ci16_le (ci16 = true, scaled by 1/32768). Output c is channel c, complex float, or for a ci16 file with output_type "sc16" the complex int16 samples as they are (half the bytes: for the multi-CIT canceller's sc16 input). Without repeat the last item of every output carries the tag "eos" (PMT_T) and the block then finishes; with repeat the file loops forever. The metadata is read and checked by the Python sigmf_source, which wraps this block.

Constructor Specific Documentation:



Args:
    data_path : the data file
    num_channels : interleaved channels per frame (>= 1)
    ci16 : true: ci16_le samples, false: cf32_le
    num_samples : frames to play (<= the frames in the file)
    repeat : loop forever instead of ending with "eos"
    output_type : "fc32" or "sc16" (ci16 files only))doc";


static const char* __doc_gr_bistatic_recording_source_samples_played = R"doc(Frames played so far (all loops).)doc";
