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
    const double d_sample_rate_hz;
    uint64_t d_pos = 0;    // frame in the file
    uint64_t d_played = 0; // frames produced
    std::vector<char> d_raw;
    const pmt::pmt_t d_eos;
    uint64_t d_nonfinite = 0;        // frames with a NaN/Inf value
    int64_t d_first_nonfinite = -1;  // frame index of the first one
    bool d_have_start_time = false;
    uint64_t d_start_secs = 0;
    double d_start_frac = 0.0;

    void seek_start();
    void locate_nonfinite(size_t frames);
    void copy_channels(gr_vector_void_star& out_items, int done, size_t got);

public:
    recording_source_impl(const std::string& data_path,
                          int num_channels,
                          bool ci16,
                          uint64_t num_samples,
                          bool repeat,
                          const std::string& output_type,
                          double sample_rate_hz);
    ~recording_source_impl() override;

    uint64_t samples_played() const override { return d_played; }
    uint64_t nonfinite_samples() const override { return d_nonfinite; }
    int64_t first_nonfinite_sample() const override { return d_first_nonfinite; }
    void set_start_time(uint64_t secs, double frac) override;
    bool stop() override;

    int work(int noutput_items,
             gr_vector_const_void_star& input_items,
             gr_vector_void_star& output_items) override;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_RECORDING_SOURCE_IMPL_H */
