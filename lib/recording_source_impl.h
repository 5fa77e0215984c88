/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_RECORDING_SOURCE_IMPL_H
#define INCLUDED_BISTATIC_RECORDING_SOURCE_IMPL_H

#include <gnuradio/bistatic/recording_source.h>
#include <pmt/pmt.h>
#include <cstdio>
#include <vector>

namespace gr {
namespace bistatic {

class recording_source_impl : public recording_source
{
private:
    std::FILE* d_file = nullptr;
    const std::string d_path;
    const int d_channels;
    const bool d_ci16;
    const size_t d_frame; // bytes per sample of all channels
    const uint64_t d_num_samples;
    const bool d_repeat;
    const bool d_sc16; // complex int16 outputs
    uint64_t d_pos = 0;    // frame in the file
    uint64_t d_played = 0; // frames produced
    std::vector<char> d_raw;
    const pmt::pmt_t d_eos;

    void seek_start();

public:
    recording_source_impl(const std::string& data_path,
                          int num_channels,
                          bool ci16,
                          uint64_t num_samples,
                          bool repeat,
                          const std::string& output_type);
    ~recording_source_impl() override;

    uint64_t samples_played() const override { return d_played; }

    int work(int noutput_items,
             gr_vector_const_void_star& input_items,
             gr_vector_void_star& output_items) override;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_RECORDING_SOURCE_IMPL_H */
