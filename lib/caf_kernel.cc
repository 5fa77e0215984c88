/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "caf_kernel.h"
#include <volk/volk.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace gr {
namespace bistatic {

namespace {

constexpr double stage2_atten_db = 100.0; // Kaiser design target of the FIR stage
constexpr double stage1_min_rate_hz = 40e3;
constexpr size_t chunk_samples = 2048;    // products of one chunk stay in L1
constexpr size_t power_history = 16;      // hops in the running median of the power

[[noreturn]] void bad(const std::string& name, const std::string& why)
{
    throw std::invalid_argument("caf_detector: " + name + " " + why);
}

// Integer if x is within a millionth of one; else -1.
long long as_integer(double x)
{
    const double r = std::round(x);
    if (r < 1.0 || std::abs(x - r) > 1e-6 * std::max(1.0, r))
        return -1;
    return (long long)r;
}

double bessel_i0(double x)
{
    double sum = 1.0, term = 1.0;
    const double q = x * x / 4.0;
    for (int k = 1; k < 200; k++) {
        term *= q / ((double)k * k);
        sum += term;
        if (term < 1e-17 * sum)
            break;
    }
    return sum;
}

// Kaiser-windowed sinc low-pass, DC gain 1, odd length.
volk::vector<float> kaiser_lowpass(double rate_hz, double pass_hz, double stop_hz, double atten_db)
{
    const double dw = (stop_hz - pass_hz) / rate_hz;
    int n = (int)std::ceil((atten_db - 7.95) / (14.36 * dw)) + 1;
    if (n % 2 == 0)
        n++;
    n = std::max(n, 3);
    const double beta = atten_db > 50 ? 0.1102 * (atten_db - 8.7)
                                      : 0.5842 * std::pow(atten_db - 21, 0.4) +
                                            0.07886 * (atten_db - 21);
    const double fc = 0.5 * (pass_hz + stop_hz) / rate_hz; // cycles/sample
    const double mid = 0.5 * (n - 1);
    std::vector<double> h(n);
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        const double t = i - mid;
        const double sinc = t == 0.0 ? 2 * fc : std::sin(2 * M_PI * fc * t) / (M_PI * t);
        const double r = t / mid;
        const double w = bessel_i0(beta * std::sqrt(std::max(0.0, 1 - r * r))) / bessel_i0(beta);
        h[i] = sinc * w;
        sum += h[i];
    }
    volk::vector<float> out(n);
    for (int i = 0; i < n; i++)
        out[i] = (float)(h[i] / sum);
    return out;
}

} // namespace

std::string caf_flags_to_string(uint32_t flags)
{
    static const std::pair<uint32_t, const char*> names[] = {
        { CAF_FLAG_GAP, "gap" },   { CAF_FLAG_NONFINITE, "nonfinite" },
        { CAF_FLAG_ZERO, "zero" }, { CAF_FLAG_BURST, "burst" },
        { CAF_FLAG_WARMUP, "warmup" },
    };
    std::string s;
    for (const auto& p : names) {
        if (flags & p.first) {
            if (!s.empty())
                s += ",";
            s += p.second;
        }
    }
    return s;
}

caf_kernel::caf_kernel(double sample_rate_hz,
                       int num_surveillance,
                       double window_s,
                       double hop_s,
                       double max_doppler_hz,
                       int delay_bins,
                       double burst_db)
    : d_fs(sample_rate_hz), d_num_elements(num_surveillance), d_delay_bins(delay_bins)
{
    if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0))
        bad("sample_rate_hz", "must be a positive number");
    if (num_surveillance < 1)
        bad("num_surveillance", "must be >= 1 (M surveillance elements)");
    if (!(std::isfinite(window_s) && window_s > 0))
        bad("window_s", "must be positive");
    if (!(std::isfinite(hop_s) && hop_s > 0))
        bad("hop_s", "must be positive");
    if (hop_s > window_s * (1 + 1e-9))
        bad("hop_s", "must not exceed window_s");
    const long long hops = as_integer(window_s / hop_s);
    if (hops < 1)
        bad("window_s", "must be an integer multiple of hop_s");
    const long long nh = as_integer(hop_s * sample_rate_hz);
    if (nh < 1)
        bad("hop_s", "times sample_rate_hz must be an integer number of samples");
    if (delay_bins < 1)
        bad("delay_bins", "must be >= 1");
    if (delay_bins > 4096)
        bad("delay_bins", "must be <= 4096");
    if (!(std::isfinite(max_doppler_hz) && max_doppler_hz > 0))
        bad("max_doppler_hz", "must be positive");
    if (max_doppler_hz * window_s < 1.0)
        bad("max_doppler_hz", "must be at least one Doppler bin (1/window_s)");
    // The decimated rate must be >= 6 f_max, so that the stop band (from fd - f_max)
    // starts above 5 f_max: rotor lines at 4 f_max never fold into the span.
    if (6.0 * max_doppler_hz > sample_rate_hz)
        bad("max_doppler_hz", "must be <= sample_rate_hz/6 (decimated rate >= 6*max_doppler_hz)");
    if (!(burst_db > 0))
        bad("burst_db", "must be positive");

    d_hop_samples = (size_t)nh;
    d_hops_per_window = (int)hops;
    d_bin_hz = 1.0 / window_s;
    d_half_bins = (int)std::floor(max_doppler_hz * window_s + 1e-9);
    d_channels = d_delay_bins * d_num_elements;
    d_burst_ratio = std::pow(10.0, burst_db / 10.0);

    // Total decimation D: the largest divisor of the hop with fs/D >= 6 f_max.
    const double fd_min = 6.0 * max_doppler_hz;
    long long dtot = 1;
    for (long long d = 1; d <= nh; d++)
        if (nh % d == 0 && sample_rate_hz / d >= fd_min)
            dtot = d;
    // Stage 1 (CIC-2) decimation D1: largest divisor of D keeping fs/D1 >= 40 kHz
    // and >= 200 f_max (so the CIC-2 nulls reject >= ~90 dB within +-f_max of every
    // multiple of fs/D1), and leaving D2 >= 4 for the FIR.
    const double f1_min = std::max(stage1_min_rate_hz, 200.0 * max_doppler_hz);
    long long d1 = 1;
    for (long long d = 1; d <= dtot; d++)
        if (dtot % d == 0 && sample_rate_hz / d >= f1_min && dtot / d >= 4)
            d1 = d;
    d_d1 = (int)d1;
    d_d2 = (int)(dtot / d1);
    d_blocks_per_hop = (int)(nh / d1);
    d_dec_per_hop = (int)(nh / dtot);
    d_ndec = d_dec_per_hop * d_hops_per_window;
    d_nfft = oversample * d_ndec;
    d_fine_bins = 2 * oversample * d_half_bins + 1;
    if (oversample * d_half_bins >= d_nfft / 2)
        bad("max_doppler_hz", "too large for the decimated rate");

    // Stage 2: pass +-f_max, stop from fd - f_max (everything that would fold into
    // the span), at rate f1.
    const double f1 = sample_rate_hz / d_d1;
    const double fd = f1 / d_d2;
    d_taps2 = kaiser_lowpass(f1, max_doppler_hz, fd - max_doppler_hz, stage2_atten_db);
    const int l2 = (int)d_taps2.size();
    // The newest input sample of a stage-1 output is D1 samples after the centre of
    // its triangle (weights 1..D1 on the older block, D1-1..0 on the newer one);
    // stage 2 adds (L2 - 1)/2 stage-1 samples.
    d_group_delay = d_d1 + 0.5 * (l2 - 1) * d_d1;
    // Hann taper, symmetric about the window centre; sum 1 so that R is a mean.
    d_taper.resize(d_ndec);
    double tsum = 0.0;
    for (int i = 0; i < d_ndec; i++)
        tsum += 0.5 - 0.5 * std::cos(2 * M_PI * (i + 0.5) / d_ndec);
    for (int i = 0; i < d_ndec; i++)
        d_taper[i] = (float)((0.5 - 0.5 * std::cos(2 * M_PI * (i + 0.5) / d_ndec)) / tsum);

    // Buffers
    const size_t chunk_blocks = std::max<size_t>(1, chunk_samples / d_d1);
    d_chunk_blocks = chunk_blocks;
    d_stage_ref.assign(d_d1, 0);
    d_stage_surv.assign((size_t)d_num_elements * d_d1, 0);
    d_stage_ptrs.resize(d_num_elements);
    for (int m = 0; m < d_num_elements; m++)
        d_stage_ptrs[m] = &d_stage_surv[(size_t)m * d_d1];
    // the moments take four delays at a time: at least 3 samples of history
    d_rext_hist = std::max(d_delay_bins, 4) - 1;
    d_rext.assign(d_rext_hist + chunk_blocks * d_d1, 0);
    d_rext_swapped.assign(d_rext.size(), 0);
    d_moments.assign(8 * chunk_blocks, 0);
    d_moments_fn = caf_moments_best();
    d_prev_moments.assign(2 * (size_t)d_channels, 0);
    d_s2_cap = l2 - 1 + 4 * chunk_blocks + 16;
    d_s2.assign(d_s2_cap * d_channels, 0);
    d_s2_len = l2 - 1;
    d_ring.assign((size_t)d_ndec * d_channels, 0);
    d_pow_surv.assign(d_num_elements, 0.0);
    d_hop_flags.assign(d_hops_per_window, 0);
    d_pow_hist.assign(1 + d_num_elements, std::vector<double>());
    d_fft = std::make_unique<fft_plan>(d_nfft, true);
    d_spec.assign((size_t)d_channels * d_fine_bins, 0);
    d_stat.assign((size_t)d_delay_bins * d_fine_bins, 0.0f);
}

caf_kernel::~caf_kernel() = default;

double caf_kernel::window_centre_sample() const
{
    const double last = (double)(d_hop_index + 1) * d_hop_samples - 1.0 - d_group_delay;
    return last - 0.5 * (d_ndec - 1) * decimation();
}

void caf_kernel::reset_filters()
{
    std::fill(d_prev_moments.begin(), d_prev_moments.end(), gr_complex(0));
    const size_t l2 = d_taps2.size();
    for (int c = 0; c < d_channels; c++)
        std::fill_n(&d_s2[c * d_s2_cap], l2 - 1, gr_complex(0));
    d_s2_len = l2 - 1;
    std::fill_n(d_rext.begin(), d_rext_hist, gr_complex(0));
    std::fill_n(d_rext_swapped.begin(), d_rext_hist, gr_complex(0));
}

void caf_kernel::mark_gap()
{
    d_pending_flags |= CAF_FLAG_GAP;
    reset_filters();
    // samples of a partial block before the gap must not meet those after it
    std::fill_n(d_stage_ref.begin(), d_stage_fill, gr_complex(0));
    for (int m = 0; m < d_num_elements; m++)
        std::fill_n(&d_stage_surv[(size_t)m * d_d1], d_stage_fill, gr_complex(0));
}

void caf_kernel::process(const gr_complex* ref,
                         const gr_complex* const* surv,
                         size_t n,
                         const hop_callback& on_hop)
{
    const size_t chunk_blocks = d_chunk_blocks;
    std::vector<const gr_complex*> cur(surv, surv + d_num_elements);
    while (n > 0) {
        if (d_stage_fill > 0 || n < (size_t)d_d1) {
            // a block split across calls is staged
            const size_t k = std::min(n, (size_t)d_d1 - d_stage_fill);
            std::copy_n(ref, k, &d_stage_ref[d_stage_fill]);
            for (int m = 0; m < d_num_elements; m++) {
                std::copy_n(cur[m], k, &d_stage_surv[(size_t)m * d_d1 + d_stage_fill]);
                cur[m] += k;
            }
            ref += k;
            n -= k;
            d_samples += k;
            d_stage_fill += k;
            if (d_stage_fill == (size_t)d_d1) {
                d_stage_fill = 0;
                process_blocks(d_stage_ref.data(), d_stage_ptrs.data(), 1);
            }
        } else {
            const size_t nb = std::min({ n / d_d1,
                                         (size_t)(d_blocks_per_hop - d_blocks_in_hop),
                                         chunk_blocks });
            process_blocks(ref, cur.data(), nb);
            const size_t k = nb * d_d1;
            ref += k;
            for (int m = 0; m < d_num_elements; m++)
                cur[m] += k;
            n -= k;
            d_samples += k;
        }
        if (d_blocks_in_hop == d_blocks_per_hop)
            end_of_hop(on_hop);
    }
}

void caf_kernel::process_blocks(const gr_complex* ref,
                                const gr_complex* const* surv,
                                size_t nblocks)
{
    const size_t len = nblocks * d_d1;
    const size_t hist = d_rext_hist;
    const int l2 = (int)d_taps2.size();

    // hop statistics: sum |x|^2 (NaN/Inf propagate into it)
    float p = 0.0f;
    volk_32f_x2_dot_prod_32f(&p, (const float*)ref, (const float*)ref, 2 * len);
    d_pow_ref += p;
    for (int m = 0; m < d_num_elements; m++) {
        volk_32f_x2_dot_prod_32f(&p, (const float*)surv[m], (const float*)surv[m], 2 * len);
        d_pow_surv[m] += p;
    }

    std::copy_n(ref, len, &d_rext[hist]);
    for (size_t i = 0; i < len; i++)
        d_rext_swapped[hist + i] = gr_complex(ref[i].imag(), ref[i].real());
    if (d_s2_len + nblocks > d_s2_cap) {
        for (int c = 0; c < d_channels; c++) {
            gr_complex* s2 = &d_s2[c * d_s2_cap];
            std::memmove(s2, s2 + d_s2_len - (l2 - 1), (l2 - 1) * sizeof(gr_complex));
        }
        d_s2_len = l2 - 1;
    }

    // Stage 1 (triangle over two blocks, hop D1) from the block moments of the products,
    // four delays per pass; then stage 2 (FIR, every D2 stage-1 outputs) into the ring.
    size_t s2_len = d_s2_len;
    int phase = d_s2_phase, ring_pos = d_ring_pos;
    const int d1 = d_d1;
    const float inv_d1sq = 1.0f / ((float)d1 * (float)d1);
    for (int m = 0; m < d_num_elements; m++) {
        for (int next = 0; next < d_delay_bins;) {
            // delays t0..t0+3; the last group may overlap the previous one (or reach past
            // delay_bins - 1 when it is < 4): only the delays not done yet are kept
            const int t0 = std::min(next, (int)hist - 3);
            d_moments_fn(surv[m],
                         &d_rext[hist - t0 - 3],
                         &d_rext_swapped[hist - t0 - 3],
                         d1,
                         nblocks,
                         d_moments.data());
            for (int tau = next; tau < std::min(t0 + 4, d_delay_bins); tau++) {
                const int g = tau - t0, c = tau * d_num_elements + m;
                gr_complex prev_s = d_prev_moments[2 * c], prev_t = d_prev_moments[2 * c + 1];
                gr_complex* s2 = &d_s2[c * d_s2_cap];
                gr_complex* ring = &d_ring[(size_t)c * d_ndec];
                s2_len = d_s2_len;
                phase = d_s2_phase;
                ring_pos = d_ring_pos;
                for (size_t b = 0; b < nblocks; b++) {
                    const gr_complex* mo = &d_moments[2 * (4 * b + g)];
                    s2[s2_len++] =
                        (prev_t + prev_s + (float)(d1 - 1) * mo[0] - mo[1]) * inv_d1sq;
                    prev_s = mo[0];
                    prev_t = mo[1];
                    if (++phase == d_d2) {
                        phase = 0;
                        volk_32fc_32f_dot_prod_32fc(
                            &ring[ring_pos], s2 + s2_len - l2, d_taps2.data(), l2);
                        if (++ring_pos == d_ndec)
                            ring_pos = 0;
                    }
                }
                d_prev_moments[2 * c] = prev_s;
                d_prev_moments[2 * c + 1] = prev_t;
            }
            next = t0 + 4;
        }
    }
    d_s2_len = s2_len;
    d_s2_phase = phase;
    d_ring_pos = ring_pos;
    if (hist > 0) {
        std::copy_n(&d_rext[len], hist, d_rext.begin());
        std::copy_n(&d_rext_swapped[len], hist, d_rext_swapped.begin());
    }
    d_blocks_in_hop += (int)nblocks;
}

uint32_t caf_kernel::judge_hop()
{
    uint32_t flags = 0;
    std::vector<double> pw(1 + d_num_elements);
    pw[0] = d_pow_ref;
    for (int m = 0; m < d_num_elements; m++)
        pw[1 + m] = d_pow_surv[m];
    for (double x : pw) {
        if (!std::isfinite(x))
            flags |= CAF_FLAG_NONFINITE;
        else if (x == 0.0)
            flags |= CAF_FLAG_ZERO;
    }
    if (flags == 0) {
        for (size_t i = 0; i < pw.size(); i++) {
            auto h = d_pow_hist[i];
            if (h.size() < 4)
                continue;
            std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
            if (pw[i] > d_burst_ratio * h[h.size() / 2])
                flags |= CAF_FLAG_BURST;
        }
    }
    // Every usable power enters the median, bursts too: a lasting gain step becomes
    // the new normal after half the history instead of flagging forever.
    for (size_t i = 0; i < pw.size(); i++) {
        if (!std::isfinite(pw[i]) || pw[i] <= 0.0)
            continue;
        auto& h = d_pow_hist[i];
        if (h.size() < power_history)
            h.push_back(pw[i]);
        else
            h[d_pow_hist_pos % power_history] = pw[i];
    }
    d_pow_hist_pos++;
    return flags;
}

void caf_kernel::end_of_hop(const hop_callback& on_hop)
{
    const uint32_t bad_data = CAF_FLAG_NONFINITE | CAF_FLAG_ZERO | CAF_FLAG_BURST;
    const uint32_t flags = d_pending_flags | judge_hop();
    d_hop_index = d_hops_done;
    d_hop_flags[d_hop_index % d_hops_per_window] = flags;
    if (flags & bad_data) {
        // exclude the hop: its decimated products are zeroed, and no filter state
        // carries its samples into the next hop
        for (int c = 0; c < d_channels; c++) {
            gr_complex* ring = &d_ring[(size_t)c * d_ndec];
            for (int i = 1; i <= d_dec_per_hop; i++)
                ring[(d_ring_pos - i + d_ndec) % d_ndec] = 0;
        }
        reset_filters();
    }
    uint32_t wf = 0;
    for (uint32_t f : d_hop_flags)
        wf |= f;
    if (d_hop_index + 1 < (uint64_t)d_hops_per_window)
        wf |= CAF_FLAG_WARMUP;
    d_window_flags = wf;
    if (wf == 0)
        compute_spectra();
    on_hop(*this);

    d_hops_done++;
    d_blocks_in_hop = 0;
    d_pending_flags = 0;
    d_pow_ref = 0.0;
    std::fill(d_pow_surv.begin(), d_pow_surv.end(), 0.0);
}

void caf_kernel::compute_spectra()
{
    gr_complex* in = d_fft->get_inbuf();
    const gr_complex* out = d_fft->get_outbuf();
    const int first = d_ndec - d_ring_pos; // oldest sample is at d_ring_pos
    const int kq = oversample * d_half_bins;
    for (int c = 0; c < d_channels; c++) {
        const gr_complex* ring = &d_ring[(size_t)c * d_ndec];
        std::copy(ring + d_ring_pos, ring + d_ndec, in);
        std::copy(ring, ring + d_ring_pos, in + first);
        volk_32fc_32f_multiply_32fc(in, in, d_taper.data(), d_ndec);
        std::fill(in + d_ndec, in + d_nfft, gr_complex(0));
        d_fft->execute();
        gr_complex* spec = &d_spec[(size_t)c * d_fine_bins];
        // negative frequencies wrap to the top of the FFT
        std::copy(out + d_nfft - kq, out + d_nfft, spec);
        std::copy(out, out + kq + 1, spec + kq);
    }
    const float inv_m = 1.0f / d_num_elements;
    for (int tau = 0; tau < d_delay_bins; tau++) {
        float* st = &d_stat[(size_t)tau * d_fine_bins];
        std::fill(st, st + d_fine_bins, 0.0f);
        for (int m = 0; m < d_num_elements; m++) {
            const gr_complex* spec = &d_spec[(size_t)(tau * d_num_elements + m) * d_fine_bins];
            for (int j = 0; j < d_fine_bins; j++)
                st[j] += std::norm(spec[j]);
        }
        for (int j = 0; j < d_fine_bins; j++)
            st[j] = std::sqrt(st[j] * inv_m);
    }
}

} // namespace bistatic
} // namespace gr
