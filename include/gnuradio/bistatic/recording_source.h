/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_RECORDING_SOURCE_H
#define INCLUDED_BISTATIC_RECORDING_SOURCE_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/sync_block.h>
#include <cstdint>
#include <string>

namespace gr {
namespace bistatic {

/*!
 * \brief Streams an interleaved multi-channel recording (the data file of a SigMF
 * recording) as num_channels complex outputs. \ingroup bistatic
 *
 * The file holds num_samples frames of num_channels complex samples, each cf32_le
 * (ci16 = false) or ci16_le (ci16 = true, scaled by 1/32768). Output c is channel c, complex
 * float, or for a ci16 file with output_type "sc16" the complex int16 samples as they are
 * (half the bytes: for the multi-CIT canceller's sc16 input).
 * Without repeat the last item of every output carries the tag "eos" (PMT_T) and the
 * block then finishes; with repeat the file loops forever. The metadata is read and
 * checked by the Python sigmf_source, which wraps this block.
 *
 * The file is read as it streams (a small slice at a time: nothing is mapped or read up
 * front). cf32 samples that are NaN or Inf are counted as they pass (they are passed
 * through: the CAF detector flags the windows holding them); the first one is reported
 * once through the block's logger with its time, and nonfinite_samples() /
 * first_nonfinite_sample() tell it after the run.
 * With set_start_time() the first item of every output carries an rx_time tag
 * (tuple(uint64 secs, double frac), the device time format), so that the detector
 * timestamps the recording in that time base (e.g. SigMF core:datetime).
 */
class BISTATIC_API recording_source : virtual public gr::sync_block
{
public:
    typedef std::shared_ptr<recording_source> sptr;

    /*!
     * \param data_path    the data file
     * \param num_channels interleaved channels per frame (>= 1)
     * \param ci16         true: ci16_le samples, false: cf32_le
     * \param num_samples  frames to play (<= the frames in the file)
     * \param repeat       loop forever instead of ending with "eos"
     * \param output_type  "fc32" or "sc16" (ci16 files only)
     * \param sample_rate_hz sample rate, Hz, for the time of the first NaN/Inf sample in
     *                     the log (0: the sample index only)
     */
    static sptr make(const std::string& data_path,
                     int num_channels,
                     bool ci16,
                     uint64_t num_samples,
                     bool repeat = false,
                     const std::string& output_type = "fc32",
                     double sample_rate_hz = 0.0);

    //! Frames played so far (all loops).
    virtual uint64_t samples_played() const = 0;
    //! Frames played so far holding a NaN or Inf value in any channel (cf32 files).
    virtual uint64_t nonfinite_samples() const = 0;
    //! Frame index in the file of the first NaN/Inf frame, -1 if none so far.
    virtual int64_t first_nonfinite_sample() const = 0;
    /*!
     * Tag the first item of every output with rx_time = (secs, frac): the device time
     * of the recording's first sample. Call before the flowgraph starts.
     */
    virtual void set_start_time(uint64_t secs, double frac) = 0;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_RECORDING_SOURCE_H */
