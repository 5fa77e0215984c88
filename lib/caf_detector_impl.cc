/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "caf_detector_impl.h"
#include <gnuradio/io_signature.h>
#include <algorithm>
#include <cmath>
#include <limits>

namespace gr {
namespace bistatic {

namespace {
constexpr float floor_db = -150.0f; // vector value of invalid windows, and lower clamp

int checked_elements(int m)
{
    if (m < 1)
        throw std::invalid_argument(
            "caf_detector: num_surveillance must be >= 1 (M surveillance elements)");
    return m;
}
int checked_vlen(double max_doppler_hz, double window_s)
{
    if (!(max_doppler_hz > 0 && window_s > 0 && max_doppler_hz * window_s >= 1.0))
        throw std::invalid_argument("caf_detector: max_doppler_hz must be at least one "
                                    "Doppler bin (1/window_s), window_s positive");
    return 2 * (int)std::floor(max_doppler_hz * window_s + 1e-9) + 1;
}
int checked_hop(double sample_rate_hz, double hop_s)
{
    const double n = hop_s * sample_rate_hz;
    const double r = std::round(n);
    if (!(std::isfinite(n) && r >= 1 && std::abs(n - r) <= 1e-6 * std::max(1.0, r)))
        throw std::invalid_argument(
            "caf_detector: hop_s times sample_rate_hz must be an integer number of samples");
    if (r > (double)std::numeric_limits<int>::max())
        throw std::invalid_argument("caf_detector: hop_s too long");
    return (int)r;
}
} // namespace

caf_detector::sptr caf_detector::make(double sample_rate_hz,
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
                                      int censor_cells)
{
    return gnuradio::make_block_sptr<caf_detector_impl>(sample_rate_hz,
                                                        num_surveillance,
                                                        window_s,
                                                        hop_s,
                                                        max_doppler_hz,
                                                        delay_bins,
                                                        gamma,
                                                        cfar_cells,
                                                        guard_cells,
                                                        min_doppler_hz,
                                                        receiver,
                                                        censor_cells);
}

caf_detector_impl::caf_detector_impl(double sample_rate_hz,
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
                                     int censor_cells)
    : gr::sync_decimator(
          "caf_detector",
          gr::io_signature::make(1 + checked_elements(num_surveillance),
                                 1 + num_surveillance,
                                 sizeof(gr_complex)),
          gr::io_signature::make(
              1, 1, sizeof(float) * checked_vlen(max_doppler_hz, window_s)),
          checked_hop(sample_rate_hz, hop_s)),
      d_kernel(sample_rate_hz,
               num_surveillance,
               window_s,
               hop_s,
               max_doppler_hz,
               delay_bins),
      d_cfar(d_kernel.half_bins(),
             d_kernel.bin_hz(),
             caf_kernel::oversample,
             gamma,
             cfar_cells,
             guard_cells,
             min_doppler_hz,
             censor_cells),
      d_nbins(d_kernel.doppler_bins()),
      d_max_doppler_hz(max_doppler_hz),
      d_receiver(pmt::intern(receiver)),
      d_port(pmt::mp("detections")),
      d_rx_time(pmt::mp("rx_time")),
      d_eos(pmt::mp("eos")),
      d_coarse(d_nbins),
      d_coarse_delay(d_nbins),
      d_fine(d_nbins)
{
    message_port_register_out(d_port);
    // time is ours to interpret; downstream vectors are per hop
    set_tag_propagation_policy(TPP_DONT);
}

caf_detector_impl::~caf_detector_impl() {}

void caf_detector_impl::set_gamma(double gamma)
{
    gr::thread::scoped_lock guard(d_setlock);
    d_cfar.set_gamma(gamma);
}
double caf_detector_impl::gamma() const { return d_cfar.gamma(); }

void caf_detector_impl::set_min_doppler_hz(double min_doppler_hz)
{
    gr::thread::scoped_lock guard(d_setlock);
    d_cfar.set_min_doppler_hz(min_doppler_hz);
}
double caf_detector_impl::min_doppler_hz() const { return d_cfar.min_doppler_hz(); }

void caf_detector_impl::handle_rx_time(uint64_t offset, const pmt::pmt_t& value)
{
    if (!pmt::is_tuple(value) || pmt::length(value) < 2) {
        d_logger->warn("rx_time tag at {} is not a (secs, frac) tuple: ignored", offset);
        return;
    }
    const pmt::pmt_t s = pmt::tuple_ref(value, 0), f = pmt::tuple_ref(value, 1);
    uint64_t secs;
    if (pmt::is_uint64(s))
        secs = pmt::to_uint64(s);
    else if (pmt::is_integer(s))
        secs = (uint64_t)std::max<long>(0, pmt::to_long(s));
    else {
        d_logger->warn("rx_time tag at {}: seconds not an integer: ignored", offset);
        return;
    }
    if (!pmt::is_real(f) && !pmt::is_integer(f)) {
        d_logger->warn("rx_time tag at {}: fraction not a number: ignored", offset);
        return;
    }
    const double frac = pmt::to_double(f);
    const double fs = d_kernel.sample_rate_hz();
    if (d_have_tag) {
        // predicted minus tagged time, in seconds (secs parts subtracted exactly)
        const double predicted = ((double)d_base_secs - (double)secs) + d_base_frac +
                                 (double)(offset - d_base_n) / fs;
        const double err = predicted - frac;
        if (std::abs(err) > 1.0 / fs) {
            d_logger->info("rx_time jump of {:.9f} s at sample {}: gap", -err, offset);
            d_kernel.mark_gap();
        }
    }
    d_have_tag = true;
    d_base_n = offset;
    d_base_secs = secs;
    d_base_frac = frac;
}

void caf_detector_impl::on_hop(const caf_kernel& k, float* out_vec, uint64_t out_item)
{
    const double centre = k.window_centre_sample();
    const double time_s = time_of_sample(centre);
    // the raster row's time, for a time raster or a file sink: rx_time of its window centre,
    // whole seconds kept apart so that GPS time keeps its sub-microsecond fraction
    const double since_base = d_base_frac + (centre - (double)d_base_n) / d_kernel.sample_rate_hz();
    double whole = std::floor(since_base);
    if ((double)d_base_secs + whole < 0) // a warm-up window before time 0
        whole = -(double)d_base_secs;
    add_item_tag(0,
                 out_item,
                 d_rx_time,
                 pmt::make_tuple(pmt::from_uint64((uint64_t)((double)d_base_secs + whole)),
                                 pmt::from_double(since_base - whole)));
    const bool valid = k.window_valid();
    const int nb = d_nbins, q = caf_kernel::oversample, m = k.num_elements();

    cfar_detection baseline;
    d_dets.clear();
    bool have_baseline = false;
    if (valid) {
        for (int b = 0; b < nb; b++) {
            int best = 0;
            float v = k.fine_stat(0)[b * q];
            for (int tau = 1; tau < k.delay_bins(); tau++) {
                const float x = k.fine_stat(tau)[b * q];
                if (x > v) {
                    v = x;
                    best = tau;
                }
            }
            d_coarse[b] = v;
            d_coarse_delay[b] = best;
            d_fine[b] = k.fine_stat(best);
            out_vec[b] = std::max(floor_db, 20.0f * std::log10(std::max(v, 1e-30f)));
        }
        // the setters change gamma / the notch from other threads
        gr::thread::scoped_lock guard(d_setlock);
        have_baseline = d_cfar.detect(d_coarse.data(), d_fine, d_dets, baseline);
    } else {
        std::fill(out_vec, out_vec + nb, floor_db);
    }

    const size_t n = d_dets.size();
    std::vector<int32_t> delay(n);
    std::vector<gr_complex> snaps(n * m);
    for (size_t i = 0; i < n; i++) {
        delay[i] = d_coarse_delay[d_dets[i].bin];
        for (int e = 0; e < m; e++)
            snaps[i * m + e] = k.fine_value(delay[i], e, d_dets[i].fine_index);
    }
    publish(time_s,
            valid,
            caf_flags_to_string(k.window_flags()),
            d_dets,
            delay,
            snaps,
            have_baseline ? &baseline : nullptr);
}

double caf_detector_impl::time_of_sample(double sample) const
{
    return (double)d_base_secs +
           (d_base_frac + (sample - (double)d_base_n) / d_kernel.sample_rate_hz());
}

// One detections dict; the schema lives in python/bistatic/detection.py.
void caf_detector_impl::publish(double time_s,
                                bool valid,
                                const std::string& flags,
                                const std::vector<cfar_detection>& dets,
                                const std::vector<int32_t>& delay,
                                const std::vector<gr_complex>& snaps,
                                const cfar_detection* baseline)
{
    const size_t n = dets.size();
    std::vector<double> dop(n), mag(n), thr(n), snr(n);
    for (size_t i = 0; i < n; i++) {
        dop[i] = dets[i].doppler_hz;
        mag[i] = dets[i].magnitude;
        thr[i] = dets[i].threshold;
        snr[i] = dets[i].snr_db;
    }
    pmt::pmt_t d = pmt::make_dict();
    d = pmt::dict_add(d, pmt::mp("receiver"), d_receiver);
    d = pmt::dict_add(d, pmt::mp("time_s"), pmt::from_double(time_s));
    d = pmt::dict_add(d, pmt::mp("hop_index"), pmt::from_uint64(d_kernel.hop_index()));
    d = pmt::dict_add(d, pmt::mp("valid"), pmt::from_bool(valid));
    d = pmt::dict_add(d, pmt::mp("flags"), pmt::intern(flags));
    d = pmt::dict_add(d, pmt::mp("doppler_hz"), pmt::init_f64vector(n, dop));
    d = pmt::dict_add(d, pmt::mp("magnitude"), pmt::init_f64vector(n, mag));
    d = pmt::dict_add(d, pmt::mp("threshold"), pmt::init_f64vector(n, thr));
    d = pmt::dict_add(d, pmt::mp("snr_db"), pmt::init_f64vector(n, snr));
    d = pmt::dict_add(d, pmt::mp("delay_samples"), pmt::init_s32vector(n, delay));
    d = pmt::dict_add(d,
                      pmt::mp("baseline_doppler_hz"),
                      pmt::from_double(baseline ? baseline->doppler_hz : std::nan("")));
    d = pmt::dict_add(d,
                      pmt::mp("baseline_magnitude"),
                      pmt::from_double(baseline ? baseline->magnitude : 0.0));
    d = pmt::dict_add(
        d, pmt::mp("num_elements"), pmt::from_uint64((uint64_t)d_kernel.num_elements()));
    d = pmt::dict_add(d, pmt::mp("snapshots"), pmt::init_c32vector(snaps.size(), snaps));
    message_port_pub(d_port, d);
}

int caf_detector_impl::work(int noutput_items,
                            gr_vector_const_void_star& input_items,
                            gr_vector_void_star& output_items)
{
    const int m = d_kernel.num_elements();
    const size_t hop = d_kernel.hop_samples();
    const size_t n_in = (size_t)noutput_items * hop;
    const uint64_t start = nitems_read(0);
    float* out = static_cast<float*>(output_items[0]);

    std::vector<tag_t> tags;
    get_tags_in_range(tags, 0, start, start + n_in, d_rx_time);
    std::sort(tags.begin(), tags.end(), [](const tag_t& a, const tag_t& b) {
        return a.offset < b.offset;
    });

    const gr_complex* ref = static_cast<const gr_complex*>(input_items[0]);
    std::vector<const gr_complex*> surv(m);
    for (int e = 0; e < m; e++)
        surv[e] = static_cast<const gr_complex*>(input_items[1 + e]);

    int produced = 0;
    const auto cb = [&](const caf_kernel& k) {
        on_hop(k, out + (size_t)produced * d_nbins, nitems_written(0) + produced);
        produced++;
    };
    size_t pos = 0;
    const auto feed = [&](size_t upto) {
        if (upto <= pos)
            return;
        std::vector<const gr_complex*> sp(m);
        for (int e = 0; e < m; e++)
            sp[e] = surv[e] + pos;
        d_kernel.process(ref + pos, sp.data(), upto - pos, cb);
        pos = upto;
    };
    for (const auto& t : tags) {
        feed((size_t)(t.offset - start));
        handle_rx_time(t.offset, t.value);
    }
    feed(n_in);
    if (produced != noutput_items)
        d_logger->error("produced {} hops for {} output items", produced, noutput_items);

    // End of a recording: a last message, so that offline trackers know every hop has come
    // (GNU Radio gives blocks no end-of-stream callback; stop() is too late for messages).
    std::vector<tag_t> eos;
    get_tags_in_range(eos, 0, start, start + n_in, d_eos);
    if (!eos.empty())
        publish(time_of_sample((double)(start + n_in)), false, "eos", {}, {}, {}, nullptr);
    return produced;
}

} /* namespace bistatic */
} /* namespace gr */
