/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "multicit_canceller_impl.h"
#include "item_type.h"
#include <gnuradio/block_detail.h>
#include <gnuradio/buffer_reader.h>
#include <gnuradio/io_signature.h>
#include <algorithm>
#include <stdexcept>

namespace gr {
namespace bistatic {

multicit_canceller::sptr multicit_canceller::make(double sample_rate_hz,
                                                  int num_surveillance,
                                                  int taps,
                                                  double cit_s,
                                                  int doppler_taps,
                                                  double regularization,
                                                  int estimation_decimation,
                                                  int lead_taps,
                                                  const std::string& input_type)
{
    return gnuradio::make_block_sptr<multicit_canceller_impl>(sample_rate_hz,
                                                              num_surveillance,
                                                              taps,
                                                              cit_s,
                                                              doppler_taps,
                                                              regularization,
                                                              estimation_decimation,
                                                              lead_taps,
                                                              input_type);
}

static int checked_ports(int num_surveillance)
{
    // validated before the io signature is built, so the message names the parameter
    if (num_surveillance < 1)
        throw std::invalid_argument("multicit_canceller: num_surveillance must be >= 1, got " +
                                    std::to_string(num_surveillance));
    return 1 + num_surveillance;
}

static bool is_sc16(const std::string& input_type)
{
    return is_sc16_item("multicit_canceller", "input_type", input_type);
}

multicit_canceller_impl::multicit_canceller_impl(double sample_rate_hz,
                                                 int num_surveillance,
                                                 int taps,
                                                 double cit_s,
                                                 int doppler_taps,
                                                 double regularization,
                                                 int estimation_decimation,
                                                 int lead_taps,
                                                 const std::string& input_type)
    : gr::block("multicit_canceller",
                gr::io_signature::make(checked_ports(num_surveillance),
                                       checked_ports(num_surveillance),
                                       is_sc16(input_type) ? sizeof(multicit_kernel::cshort)
                                                           : sizeof(gr_complex)),
                gr::io_signature::make(checked_ports(num_surveillance),
                                       checked_ports(num_surveillance),
                                       sizeof(gr_complex))),
      d_kernel(sample_rate_hz,
               num_surveillance,
               taps,
               cit_s,
               doppler_taps,
               regularization,
               estimation_decimation,
               lead_taps),
      d_sc16(is_sc16(input_type))
{
    // the output lags the consumed input by the estimation look-ahead, so tags are kept
    // here and re-attached when the items with the same absolute offset are produced
    set_tag_propagation_policy(TPP_DONT);
    // the kernel works in FFT blocks of ~1000 samples and the look-ahead is 0.5 s: small
    // buffers only add work() calls and thread switches (tests/bench/run, one core, chain
    // scheduler time 0.25 s -> 0.06 s per 40 s of signal with 2^18 instead of 2^15 items)
    set_min_output_buffer(1 << 18);
    // the 0.5 s look-ahead stays in the input buffers (no copy of our own): GNU Radio keeps
    // history() - 1 consumed items readable in front of the new ones
    set_history((unsigned)d_kernel.history_samples() + 1);
    message_port_register_out(pmt::mp("direct_path"));
}

void multicit_canceller_impl::publish_direct_path()
{
    static const pmt::pmt_t port = pmt::mp("direct_path");
    for (const auto& e : d_kernel.take_direct_path_estimates()) {
        pmt::pmt_t d = pmt::make_dict();
        d = pmt::dict_add(d, pmt::mp("time_s"),
                          pmt::from_double((double)e.centre_sample / d_kernel.sample_rate_hz()));
        d = pmt::dict_add(d, pmt::mp("offset"), pmt::from_uint64((uint64_t)e.centre_sample));
        d = pmt::dict_add(d, pmt::mp("lag_samples"), pmt::from_long(e.lag_samples));
        d = pmt::dict_add(d, pmt::mp("delay_samples"), pmt::from_double(e.delay_samples));
        d = pmt::dict_add(d, pmt::mp("coefficients"), pmt::init_c32vector(e.coefficients.size(), e.coefficients));
        d = pmt::dict_add(d, pmt::mp("std_error"), pmt::init_f32vector(e.std_error.size(), e.std_error));
        d = pmt::dict_add(d, pmt::mp("misfit"), pmt::init_f32vector(e.misfit.size(), e.misfit));
        message_port_pub(port, d);
    }
}

multicit_canceller_impl::~multicit_canceller_impl() {}

void multicit_canceller_impl::set_regularization(double regularization)
{
    gr::thread::scoped_lock lock(d_setlock);
    d_kernel.set_regularization(regularization);
}

double multicit_canceller_impl::regularization() const { return d_kernel.regularization(); }

bool multicit_canceller_impl::stream_ended() const
{
    // The joint stream ends with its first input that is done and drained: no sample can
    // be paired with the others' any more, whatever they still hold or will write.
    auto det = detail();
    if (!det)
        return false;
    for (int i = 0; i < det->ninputs(); i++) {
        auto r = det->input(i);
        // done() first: once the writer is done, items_available() is final (it counts
        // the history, which is never consumed)
        if (r->done() && r->items_available() <= (int)history() - 1)
            return true;
    }
    return false;
}

void multicit_canceller_impl::forecast(int noutput_items, gr_vector_int& ninput_items_required)
{
    // Ready outputs, or the end-of-stream flush, need no new input; otherwise any input
    // helps. Asking for input on an ended stream would let the scheduler end the block
    // with the look-ahead tail still held.
    const bool can_work = d_kernel.available() > 0 || (!d_flushed && stream_ended());
    for (auto& n : ninput_items_required)
        n = (int)history() - 1 + (can_work ? 0 : 1);
}

template <typename T>
int multicit_canceller_impl::push_as(int64_t first,
                                     const gr_vector_const_void_star& input_items,
                                     int avail)
{
    std::vector<const T*> surv(input_items.size() - 1);
    for (size_t m = 0; m < surv.size(); m++)
        surv[m] = static_cast<const T*>(input_items[m + 1]);
    return (int)d_kernel.push(
        first, static_cast<const T*>(input_items[0]), surv.data(), (size_t)std::max(avail, 0));
}

int multicit_canceller_impl::general_work(int noutput_items,
                                          gr_vector_int& ninput_items,
                                          gr_vector_const_void_star& input_items,
                                          gr_vector_void_star& output_items)
{
    gr::thread::scoped_lock lock(d_setlock);
    const int M = d_kernel.num_surveillance();
    const int nports = M + 1;

    // in[0] is sample nitems_read - (history - 1): the kernel's view of the look-ahead
    const int hist = (int)history() - 1;
    const int avail = *std::min_element(ninput_items.begin(), ninput_items.end());
    const uint64_t read = nitems_read(0);
    const int64_t first = (int64_t)read - hist;
    // takes what the history can hold; pop below makes room
    const int nin = d_sc16 ? push_as<multicit_kernel::cshort>(first, input_items, avail)
                           : push_as<gr_complex>(first, input_items, avail);
    if (nin > 0) {
        std::vector<gr::tag_t> tags;
        for (int i = 0; i < nports; i++) {
            get_tags_in_range(tags, i, read, read + nin);
            for (auto& t : tags)
                d_pending_tags.emplace_back(i, t);
        }
        std::stable_sort(d_pending_tags.begin(),
                         d_pending_tags.end(),
                         [](const std::pair<int, gr::tag_t>& a,
                            const std::pair<int, gr::tag_t>& b) {
                             return a.second.offset < b.second.offset;
                         });
        consume_each(nin);
    } else if (!d_flushed && stream_ended()) {
        d_kernel.finish(); // end of stream: the held-back tail is released
        d_flushed = true;
    }
    publish_direct_path();

    const int nout = (int)std::min<size_t>(d_kernel.available(), (size_t)noutput_items);
    if (nout > 0) {
        std::vector<gr_complex*> surv(M);
        for (int m = 0; m < M; m++)
            surv[m] = static_cast<gr_complex*>(output_items[m + 1]);
        d_kernel.pop(static_cast<gr_complex*>(output_items[0]), surv.data(), nout);
        const uint64_t limit = nitems_written(0) + nout;
        while (!d_pending_tags.empty() && d_pending_tags.front().second.offset < limit) {
            add_item_tag(d_pending_tags.front().first, d_pending_tags.front().second);
            d_pending_tags.pop_front();
        }
    }
    return nout;
}

} /* namespace bistatic */
} /* namespace gr */
