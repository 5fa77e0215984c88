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


The file is read as it streams (a small slice at a time: nothing is mapped or read up front). cf32 samples that are NaN or Inf are counted as they pass (they are passed through: the CAF detector flags the windows holding them); the first one is reported once through the block's logger with its time, and nonfinite_samples() / first_nonfinite_sample() tell it after the run. With set_start_time() the first item of every output carries an rx_time tag (tuple(uint64 secs, double frac), the device time format), so that the detector timestamps the recording in that time base (e.g. SigMF core:datetime).

Constructor Specific Documentation:



Args:
    data_path : the data file
    num_channels : interleaved channels per frame (>= 1)
    ci16 : true: ci16_le samples, false: cf32_le
    num_samples : frames to play (<= the frames in the file)
    repeat : loop forever instead of ending with "eos"
    output_type : "fc32" or "sc16" (ci16 files only)
    sample_rate_hz : sample rate, Hz, for the time of the first NaN/Inf sample in the log (0: the sample index only))doc";


static const char* __doc_gr_bistatic_recording_source_recording_source = R"doc()doc";


static const char* __doc_gr_bistatic_recording_source_make = R"doc(Streams an interleaved multi-channel recording (the data file of a SigMF recording) as num_channels complex outputs.

The file holds num_samples frames of num_channels complex samples, each cf32_le (ci16 = false) or ci16_le (ci16 = true, scaled by 1/32768). Output c is channel c, complex float, or for a ci16 file with output_type "sc16" the complex int16 samples as they are (half the bytes: for the multi-CIT canceller's sc16 input). Without repeat the last item of every output carries the tag "eos" (PMT_T) and the block then finishes; with repeat the file loops forever. The metadata is read and checked by the Python sigmf_source, which wraps this block.


The file is read as it streams (a small slice at a time: nothing is mapped or read up front). cf32 samples that are NaN or Inf are counted as they pass (they are passed through: the CAF detector flags the windows holding them); the first one is reported once through the block's logger with its time, and nonfinite_samples() / first_nonfinite_sample() tell it after the run. With set_start_time() the first item of every output carries an rx_time tag (tuple(uint64 secs, double frac), the device time format), so that the detector timestamps the recording in that time base (e.g. SigMF core:datetime).

Constructor Specific Documentation:



Args:
    data_path : the data file
    num_channels : interleaved channels per frame (>= 1)
    ci16 : true: ci16_le samples, false: cf32_le
    num_samples : frames to play (<= the frames in the file)
    repeat : loop forever instead of ending with "eos"
    output_type : "fc32" or "sc16" (ci16 files only)
    sample_rate_hz : sample rate, Hz, for the time of the first NaN/Inf sample in the log (0: the sample index only))doc";


static const char* __doc_gr_bistatic_recording_source_samples_played = R"doc(Frames played so far (all loops).)doc";


static const char* __doc_gr_bistatic_recording_source_nonfinite_samples = R"doc(Frames played so far holding a NaN or Inf value in any channel (cf32 files).)doc";


static const char* __doc_gr_bistatic_recording_source_first_nonfinite_sample = R"doc(Frame index in the file of the first NaN/Inf frame, -1 if none so far.)doc";


static const char* __doc_gr_bistatic_recording_source_set_start_time = R"doc(Tag the first item of every output with rx_time = (secs, frac): the device time of the recording's first sample. Call before the flowgraph starts.)doc";
