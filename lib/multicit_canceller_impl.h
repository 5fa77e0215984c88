/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H
#define INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H

#include "multicit_kernel.h"
#include <gnuradio/bistatic/multicit_canceller.h>
#include <deque>

namespace gr {
namespace bistatic {

class multicit_canceller_impl : public multicit_canceller
{
private:
    multicit_kernel d_kernel;
    // tags read when their input items are consumed, written when the same items are produced
    std::deque<std::pair<int, gr::tag_t>> d_pending_tags;
    bool d_flushed = false;
    const bool d_sc16; // complex int16 inputs
    bool stream_ended() const;
    void publish_direct_path(); // the sub-CITs solved since the last call, on "direct_path"
    template <typename T>
    int push_as(int64_t first, const gr_vector_const_void_star& input_items, int avail);

public:
    multicit_canceller_impl(double sample_rate_hz,
                            int num_surveillance,
                            int taps,
                            double cit_s,
                            int doppler_taps,
                            double regularization,
                            int estimation_decimation,
                            int lead_taps,
                            const std::string& input_type);
    ~multicit_canceller_impl() override;

    void forecast(int noutput_items, gr_vector_int& ninput_items_required) override;
    int general_work(int noutput_items,
                     gr_vector_int& ninput_items,
                     gr_vector_const_void_star& input_items,
                     gr_vector_void_star& output_items) override;

    void set_regularization(double regularization) override;
    double regularization() const override;
    double sample_rate_hz() const override { return d_kernel.sample_rate_hz(); }
    int num_surveillance() const override { return d_kernel.num_surveillance(); }
    int taps() const override { return d_kernel.taps(); }
    int lead_taps() const override { return d_kernel.lead_taps(); }
    double cit_s() const override { return d_kernel.cit_s(); }
    int doppler_taps() const override { return d_kernel.doppler_taps(); }
    int estimation_decimation() const override { return d_kernel.estimation_decimation(); }
    std::string input_type() const override { return d_sc16 ? "sc16" : "fc32"; }
    int segment_samples() const override { return d_kernel.segment_samples(); }
    int latency_samples() const override { return d_kernel.latency_samples(); }
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_MULTICIT_CANCELLER_IMPL_H */
