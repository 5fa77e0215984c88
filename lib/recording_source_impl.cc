/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "recording_source_impl.h"
#include "item_type.h"
#include <gnuradio/io_signature.h>
#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace gr {
namespace bistatic {

namespace {
// read and de-interleave in slices that stay in the L1/L2 cache (whole 2^18-item buffers
// made the strided pass run from L3: 15 -> 5 ns per 5-channel sample)
constexpr size_t slice_samples = 4096;

int checked_channels(int n)
{
    if (n < 1)
        throw std::invalid_argument("recording_source: num_channels must be >= 1");
    return n;
}

bool is_sc16(const std::string& output_type, bool ci16)
{
    const bool sc16 = is_sc16_item("recording_source", "output_type", output_type);
    if (sc16 && !ci16)
        throw std::invalid_argument(
            "recording_source: output_type \"sc16\" needs a ci16 recording");
    return sc16;
}

constexpr uint32_t float_exponent = 0x7f800000u; // all ones: NaN or Inf

// whether any of the n floats is NaN or Inf: one integer test per value (vectorised)
bool any_nonfinite(const uint32_t* v, size_t n)
{
    uint32_t any = 0;
    for (size_t i = 0; i < n; i++)
        any |= (uint32_t)((v[i] & float_exponent) == float_exponent);
    return any != 0;
}

// cf32 with two channels (reference + one element, the common recording): de-interleave
// and NaN/Inf test in one pass, two frames per 128-bit step. Measured 1.7 against 7.5 ns
// per frame for the separate scan and the per-channel strided copies.
bool split2_cf32(const uint64_t* in, uint64_t* out0, uint64_t* out1, size_t n)
{
    size_t i = 0;
    bool bad = false;
#ifdef __SSE2__
    const __m128i e = _mm_set1_epi32((int)float_exponent);
    __m128i acc = _mm_setzero_si128();
    for (; i + 2 <= n; i += 2) {
        const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 2 * i));
        const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 2 * i + 2));
        acc = _mm_or_si128(acc,
                           _mm_or_si128(_mm_cmpeq_epi32(_mm_and_si128(a, e), e),
                                        _mm_cmpeq_epi32(_mm_and_si128(b, e), e)));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out0 + i), _mm_unpacklo_epi64(a, b));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out1 + i), _mm_unpackhi_epi64(a, b));
    }
    bad = _mm_movemask_epi8(acc) != 0;
#endif
    for (size_t j = i; j < n; j++) {
        out0[j] = in[2 * j];
        out1[j] = in[2 * j + 1];
    }
    return any_nonfinite(reinterpret_cast<const uint32_t*>(in + 2 * i), 4 * (n - i)) || bad;
}
} // namespace

recording_source::sptr recording_source::make(const std::string& data_path,
                                              int num_channels,
                                              bool ci16,
                                              uint64_t num_samples,
                                              bool repeat,
                                              const std::string& output_type,
                                              double sample_rate_hz)
{
    return gnuradio::make_block_sptr<recording_source_impl>(
        data_path, num_channels, ci16, num_samples, repeat, output_type, sample_rate_hz);
}

recording_source_impl::recording_source_impl(const std::string& data_path,
                                             int num_channels,
                                             bool ci16,
                                             uint64_t num_samples,
                                             bool repeat,
                                             const std::string& output_type,
                                             double sample_rate_hz)
    : gr::sync_block("recording_source",
                     gr::io_signature::make(0, 0, 0),
                     gr::io_signature::make(checked_channels(num_channels),
                                            num_channels,
                                            is_sc16(output_type, ci16) ? 2 * sizeof(int16_t)
                                                                       : sizeof(gr_complex))),
      d_path(data_path),
      d_channels(num_channels),
      d_ci16(ci16),
      d_frame((ci16 ? 4 : 8) * (size_t)num_channels),
      d_num_samples(num_samples),
      d_repeat(repeat),
      d_sc16(is_sc16(output_type, ci16)),
      d_sample_rate_hz(sample_rate_hz),
      d_eos(pmt::intern("eos"))
{
    if (num_samples == 0)
        throw std::invalid_argument("recording_source: " + data_path + ": no samples to play");
    d_file = std::fopen(data_path.c_str(), "rb");
    if (!d_file)
        throw std::runtime_error("recording_source: " + data_path + ": " +
                                 std::strerror(errno));
    if (std::fseek(d_file, 0, SEEK_END) != 0 ||
        (uint64_t)std::ftell(d_file) < num_samples * (uint64_t)d_frame) {
        std::fclose(d_file);
        throw std::runtime_error("recording_source: " + data_path + ": shorter than " +
                                 std::to_string(num_samples) + " samples of " +
                                 std::to_string(d_channels) + " channels");
    }
    seek_start();
    d_raw.resize(slice_samples * d_frame);
    // large chunks: one read and one conversion per channel per call, few thread switches
    set_min_output_buffer(1 << 18);
}

recording_source_impl::~recording_source_impl()
{
    if (d_file)
        std::fclose(d_file);
}

void recording_source_impl::set_start_time(uint64_t secs, double frac)
{
    gr::thread::scoped_lock guard(d_setlock);
    d_have_start_time = true;
    d_start_secs = secs + (uint64_t)std::floor(frac);
    d_start_frac = frac - std::floor(frac);
}

// the frames holding NaN/Inf in a slice found to hold one (rare: the common case costs one
// integer test per value, see any_nonfinite)
void recording_source_impl::locate_nonfinite(size_t frames)
{
    const uint32_t* v = reinterpret_cast<const uint32_t*>(d_raw.data());
    const size_t per_frame = 2 * (size_t)d_channels;
    constexpr uint32_t exponent = float_exponent;
    for (size_t f = 0; f < frames; f++) {
        bool bad = false;
        for (size_t j = 0; j < per_frame; j++)
            bad |= (v[f * per_frame + j] & exponent) == exponent;
        if (!bad)
            continue;
        d_nonfinite++;
        if (d_first_nonfinite < 0) {
            d_first_nonfinite = (int64_t)(d_pos + f);
            if (d_sample_rate_hz > 0)
                d_logger->warn("{:s}: NaN/Inf samples from {:.6f} s (sample {:d}): passed "
                               "through, the CAF detector flags the windows holding them",
                               d_path,
                               (double)d_first_nonfinite / d_sample_rate_hz,
                               d_first_nonfinite);
            else
                d_logger->warn("{:s}: NaN/Inf samples from sample {:d}: passed through, the "
                               "CAF detector flags the windows holding them",
                               d_path,
                               d_first_nonfinite);
        }
    }
}

bool recording_source_impl::stop()
{
    if (d_nonfinite)
        d_logger->warn("{:s}: {:d} samples held NaN/Inf", d_path, d_nonfinite);
    return true;
}

void recording_source_impl::seek_start()
{
    std::fseek(d_file, 0, SEEK_SET);
    d_pos = 0;
}

// the recording's interleaved frames in d_raw to one stream per channel, from output item done
void recording_source_impl::copy_channels(gr_vector_void_star& out_items, int done, size_t got)
{
    const size_t C = (size_t)d_channels;
    for (size_t c = 0; c < C; c++) {
        if (d_sc16) { // one 32-bit move per complex int16
            const uint32_t* in = reinterpret_cast<const uint32_t*>(d_raw.data()) + c;
            uint32_t* out = static_cast<uint32_t*>(out_items[c]) + done;
            for (size_t i = 0; i < got; i++)
                out[i] = in[C * i];
            continue;
        }
        gr_complex* out = static_cast<gr_complex*>(out_items[c]) + done;
        if (d_ci16) {
            const int16_t* in = reinterpret_cast<const int16_t*>(d_raw.data()) + 2 * c;
            const float k = 1.0f / 32768.0f;
            for (size_t i = 0; i < got; i++)
                out[i] = gr_complex(k * in[2 * C * i], k * in[2 * C * i + 1]);
        } else {
            const gr_complex* in = reinterpret_cast<const gr_complex*>(d_raw.data()) + c;
            for (size_t i = 0; i < got; i++)
                out[i] = in[C * i];
        }
    }
}

int recording_source_impl::work(int noutput_items,
                                gr_vector_const_void_star& input_items,
                                gr_vector_void_star& output_items)
{
    int done = 0;
    while (done < noutput_items) {
        if (d_pos >= d_num_samples) {
            if (!d_repeat)
                break;
            seek_start();
        }
        const size_t n = (size_t)std::min<uint64_t>(
            { (uint64_t)(noutput_items - done), d_num_samples - d_pos, slice_samples });
        const size_t got = std::fread(d_raw.data(), d_frame, n, d_file);
        if (got == 0) {
            d_logger->error("{:s}: read failed at sample {:d}", d_path, d_pos);
            break;
        }
        if (!d_ci16 && d_channels == 2) {
            if (split2_cf32(reinterpret_cast<const uint64_t*>(d_raw.data()),
                            static_cast<uint64_t*>(output_items[0]) + done,
                            static_cast<uint64_t*>(output_items[1]) + done,
                            got))
                locate_nonfinite(got);
        } else {
            if (!d_ci16 && any_nonfinite(reinterpret_cast<const uint32_t*>(d_raw.data()),
                                         2 * (size_t)d_channels * got))
                locate_nonfinite(got);
            copy_channels(output_items, done, got);
        }
        done += (int)got;
        d_pos += got;
        if (got < n)
            break;
    }
    if (d_have_start_time && nitems_written(0) == 0 && done > 0) {
        const pmt::pmt_t t =
            pmt::make_tuple(pmt::from_uint64(d_start_secs), pmt::from_double(d_start_frac));
        for (int c = 0; c < d_channels; c++)
            add_item_tag(c, 0, pmt::mp("rx_time"), t);
    }
    d_played += done;
    if (!d_repeat && d_pos >= d_num_samples && done > 0) {
        const uint64_t last = nitems_written(0) + done - 1;
        for (int c = 0; c < d_channels; c++)
            add_item_tag(c, last, d_eos, pmt::PMT_T);
    }
    if (done == 0)
        return WORK_DONE;
    return done;
}

} // namespace bistatic
} // namespace gr
