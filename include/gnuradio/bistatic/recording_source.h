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
     */
    static sptr make(const std::string& data_path,
                     int num_channels,
                     bool ci16,
                     uint64_t num_samples,
                     bool repeat = false,
                     const std::string& output_type = "fc32");

    //! Frames played so far (all loops).
    virtual uint64_t samples_played() const = 0;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_RECORDING_SOURCE_H */
