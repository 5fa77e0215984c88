/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H
#define INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H

#include "caf_kernel.h"
#include "cfar.h"
#include <gnuradio/bistatic/caf_detector.h>
#include <pmt/pmt.h>

namespace gr {
namespace bistatic {

class caf_detector_impl : public caf_detector
{
private:
    caf_kernel d_kernel;
    cfar d_cfar;
    int d_nbins;
    double d_max_doppler_hz;
    pmt::pmt_t d_receiver;
    pmt::pmt_t d_port;
    pmt::pmt_t d_rx_time;
    pmt::pmt_t d_eos;
    // time base: sample d_base_n is at d_base_secs + d_base_frac seconds
    uint64_t d_base_n = 0;
    uint64_t d_base_secs = 0;
    double d_base_frac = 0.0;
    bool d_have_tag = false;
    std::vector<float> d_coarse;
    std::vector<int> d_coarse_delay;
    std::vector<const float*> d_fine;
    std::vector<cfar_detection> d_dets;

    void on_hop(const caf_kernel& k, float* out_vec, uint64_t out_item);
    double time_of_sample(double sample) const;
    void publish(double time_s,
                 bool valid,
                 const std::string& flags,
                 const std::vector<cfar_detection>& dets,
                 const std::vector<int32_t>& delay,
                 const std::vector<gr_complex>& snaps,
                 const cfar_detection* baseline);
    void handle_rx_time(uint64_t offset, const pmt::pmt_t& value);

public:
    caf_detector_impl(double sample_rate_hz,
                      int num_surveillance,
                      double window_s,
                      double hop_s,
                      double max_doppler_hz,
                      int delay_bins,
                      double gamma,
                      int cfar_cells,
                      int guard_cells,
                      double min_doppler_hz,
                      const std::string& receiver,
                      int censor_cells);
    ~caf_detector_impl() override;

    void set_gamma(double gamma) override;
    double gamma() const override;
    void set_min_doppler_hz(double min_doppler_hz) override;
    double min_doppler_hz() const override;
    int doppler_bins() const override { return d_nbins; }
    double window_s() const override
    {
        return d_kernel.hops_per_window() * hop_s();
    }
    double hop_s() const override
    {
        return d_kernel.hop_samples() / d_kernel.sample_rate_hz();
    }
    double max_doppler_hz() const override { return d_max_doppler_hz; }
    int delay_bins() const override { return d_kernel.delay_bins(); }
    int cfar_cells() const override { return d_cfar.cells(); }
    int guard_cells() const override { return d_cfar.guard(); }
    int censor_cells() const override { return d_cfar.censor(); }
    double decimated_rate_hz() const override { return d_kernel.decimated_rate_hz(); }
    double group_delay_s() const override
    {
        return d_kernel.group_delay_samples() / d_kernel.sample_rate_hz();
    }

    int work(int noutput_items,
             gr_vector_const_void_star& input_items,
             gr_vector_void_star& output_items) override;
};

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_CAF_DETECTOR_IMPL_H */
