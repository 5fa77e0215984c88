/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_CAF_KERNEL_H
#define INCLUDED_BISTATIC_CAF_KERNEL_H

#include "caf_moments.h"
#include <gnuradio/bistatic/api.h>
#include "fft_plan.h"
#include <volk/volk_alloc.hh>
#include <gnuradio/gr_complex.h>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace gr {
namespace bistatic {

//! Why a hop (and every window containing it) is not valid. Bit mask.
enum caf_flag : uint32_t {
    CAF_FLAG_GAP = 1u,       //!< discontinuity in the samples (rx_time jump)
    CAF_FLAG_NONFINITE = 2u, //!< NaN or Inf samples
    CAF_FLAG_ZERO = 4u,      //!< reference or a surveillance element all zero
    CAF_FLAG_BURST = 8u,     //!< hop power far above the running median
    CAF_FLAG_WARMUP = 16u,   //!< window not yet filled since the stream start
};

//! "gap,nonfinite,..." in the schema's vocabulary (empty string for 0).
BISTATIC_API std::string caf_flags_to_string(uint32_t flags);

/*!
 * \brief Cross-ambiguity function over a sliding window, updated every hop with
 * overlap reuse. Plain C++ (no GNU Radio block types).
 *
 * For every delay tau in 0..delay_bins-1 and surveillance element m, the
 * product z[n] = surv_m[n] conj(ref[n - tau]) is low-passed and decimated
 * once per sample (stage 1: triangular CIC-2 by D1 with nulls on every
 * multiple of fs/D1; stage 2: Kaiser FIR by D2, stop band from fd - f_max),
 * the decimated samples are kept in a ring of window_s / hop_s hops, and every
 * hop the last window is Hann-tapered, zero padded by `oversample` and FFT'd.
 * Only the bins inside +-max_doppler_hz are kept.
 *
 * Scale: R(f) is the taper-weighted mean of z[n] exp(-j 2 pi f n Ts), so an
 * echo a*ref*exp(j 2 pi f_D t) gives |R(f_D)| = |a| * mean|ref|^2.
 */
class BISTATIC_API caf_kernel
{
public:
    static constexpr int oversample = 2; //!< FFT zero-padding factor
    static constexpr double burst_db_default = 40.0;

    caf_kernel(double sample_rate_hz,
               int num_surveillance,
               double window_s,
               double hop_s,
               double max_doppler_hz,
               int delay_bins,
               double burst_db = burst_db_default);
    ~caf_kernel();
    caf_kernel(const caf_kernel&) = delete;
    caf_kernel& operator=(const caf_kernel&) = delete;

    using hop_callback = std::function<void(const caf_kernel&)>;

    /*!
     * Feed n samples of the reference and of every surveillance element
     * (surv[m][0..n-1]). on_hop is called once for every hop completed within
     * these samples, while the accessors below describe that hop.
     */
    void process(const gr_complex* ref,
                 const gr_complex* const* surv,
                 size_t n,
                 const hop_callback& on_hop);

    //! The next sample follows a discontinuity: flag the current hop "gap" and
    //! restart the filters so that no output mixes samples across it.
    void mark_gap();

    // ---- the hop just completed (valid inside on_hop) ----
    uint64_t hop_index() const { return d_hop_index; }
    uint32_t window_flags() const { return d_window_flags; }
    bool window_valid() const { return d_window_flags == 0; }
    //! Effective centre of the window, in (fractional) samples since the
    //! stream start, filter group delay included.
    double window_centre_sample() const;
    //! Spectra below are only computed for valid windows.
    //! Detection statistic sqrt(mean_m |R_m(f, tau)|^2) on the fine grid:
    //! index j = 0..fine_bins()-1 <-> f = (j - oversample*half_bins()) * fine_bin_hz().
    const float* fine_stat(int delay) const { return &d_stat[delay * d_fine_bins]; }
    gr_complex fine_value(int delay, int element, int fine_index) const
    {
        return d_spec[(delay * d_num_elements + element) * d_fine_bins + fine_index];
    }

    // ---- geometry / design ----
    int num_elements() const { return d_num_elements; }
    int delay_bins() const { return d_delay_bins; }
    int half_bins() const { return d_half_bins; }         //!< K = floor(f_max * window_s)
    int doppler_bins() const { return 2 * d_half_bins + 1; } //!< on the 1/window_s grid
    int fine_bins() const { return d_fine_bins; }
    double bin_hz() const { return d_bin_hz; }
    double fine_bin_hz() const { return d_bin_hz / oversample; }
    size_t hop_samples() const { return d_hop_samples; }
    int hops_per_window() const { return d_hops_per_window; }
    int decimation() const { return d_d1 * d_d2; }
    int stage1_decimation() const { return d_d1; }
    int stage2_decimation() const { return d_d2; }
    int stage2_taps() const { return (int)d_taps2.size(); }
    double decimated_rate_hz() const { return d_fs / (d_d1 * d_d2); }
    int window_decimated() const { return d_ndec; }
    int fft_size() const { return d_nfft; }
    //! Delay of the decimated output relative to the newest input sample.
    double group_delay_samples() const { return d_group_delay; }
    double sample_rate_hz() const { return d_fs; }
    uint64_t samples_processed() const { return d_samples; }

private:
    void process_blocks(const gr_complex* ref, const gr_complex* const* surv, size_t nblocks);
    void end_of_hop(const hop_callback& on_hop);
    void reset_filters();
    void compute_spectra();
    uint32_t judge_hop();

    // parameters and design
    double d_fs;
    int d_num_elements;
    int d_delay_bins;
    int d_channels; // delay_bins * num_elements, channel = delay * M + element
    size_t d_hop_samples;
    int d_hops_per_window;
    int d_half_bins;
    double d_bin_hz;
    int d_d1, d_d2;
    int d_blocks_per_hop;
    size_t d_chunk_blocks;
    int d_dec_per_hop; // decimated samples per hop
    int d_ndec;        // decimated samples per window
    int d_nfft;
    int d_fine_bins;
    double d_group_delay;
    double d_burst_ratio;
    // VOLK 2.5's unaligned dot-product kernels still load the taps aligned:
    // every tap array is volk-aligned.
    volk::vector<float> d_taps2;          // stage-2 FIR, DC gain 1
    volk::vector<float> d_taper;          // Hann, sum 1

    // streaming state
    uint64_t d_samples = 0;
    uint64_t d_hop_index = 0;
    uint64_t d_hops_done = 0;
    int d_blocks_in_hop = 0;
    size_t d_stage_fill = 0;              // partial block staged
    std::vector<gr_complex> d_stage_ref;  // [D1]
    std::vector<gr_complex> d_stage_surv; // [M][D1]
    std::vector<const gr_complex*> d_stage_ptrs;
    std::vector<gr_complex> d_rext;       // reference with delay history in front
    std::vector<gr_complex> d_rext_swapped; // the same, real and imaginary parts exchanged
    int d_rext_hist;                      // history samples: max(delay_bins, 4) - 1
    std::vector<gr_complex> d_moments;      // one pass's block moments [block][delay](S, T)
    caf_moments_fn d_moments_fn;            // stage-1 moments for this CPU
    std::vector<gr_complex> d_prev_moments; // per channel, (S, T) of its previous block
    volk::vector<gr_complex> d_s2;         // per channel stage-2 line [channels][cap]
    size_t d_s2_cap;
    size_t d_s2_len;                      // shared fill (channels in lockstep)
    int d_s2_phase = 0;
    std::vector<gr_complex> d_ring;       // per channel [channels][ndec]
    int d_ring_pos = 0;                   // next write, == oldest when full

    // per-hop statistics and flags
    double d_pow_ref = 0.0;
    std::vector<double> d_pow_surv;
    uint32_t d_pending_flags = 0;
    std::vector<uint32_t> d_hop_flags; // ring [hops_per_window]
    uint32_t d_window_flags = 0;
    std::vector<std::vector<double>> d_pow_hist; // per channel (ref, surv...) recent hop powers
    size_t d_pow_hist_pos = 0;

    // spectra
    std::unique_ptr<fft_plan> d_fft;
    std::vector<gr_complex> d_spec; // [channels][fine_bins]
    std::vector<float> d_stat;      // [delay][fine_bins]
};

} // namespace bistatic
} // namespace gr

#endif
