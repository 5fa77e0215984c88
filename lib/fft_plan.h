/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_FFT_PLAN_H
#define INCLUDED_BISTATIC_FFT_PLAN_H

#include <gnuradio/bistatic/api.h>
#include <gnuradio/gr_complex.h>

namespace gr {
namespace bistatic {

/*!
 * \brief Complex single-precision FFT of a fixed size with a deterministic plan.
 *
 * GNU Radio's gr::fft::fft plans with FFTW_MEASURE: the algorithm is chosen by timing it (and
 * remembered in ~/.gr_fftw_wisdom), so two runs on the same samples may use different plans
 * and give detections that differ in the last bits (up to 2e-4 Hz, and hops crossing the
 * threshold). This plan is FFTW_ESTIMATE, made on one thread with the process's FFTW wisdom
 * set aside (ESTIMATE would otherwise take any timing-based wisdom loaded for this size), so
 * the same samples give the same bits whatever the machine's load and wisdom file. Planned
 * in the constructor under gr::fft::planner::mutex() (FFTW's planner is not thread-safe).
 *
 * Buffers are FFTW-aligned and owned by the object; execute() transforms inbuf into outbuf,
 * unnormalised, forward e^{-j 2 pi k n / N}.
 */
class BISTATIC_API fft_plan
{
public:
    fft_plan(int size, bool forward);
    ~fft_plan();
    fft_plan(const fft_plan&) = delete;
    fft_plan& operator=(const fft_plan&) = delete;

    gr_complex* get_inbuf() { return d_in; }
    gr_complex* get_outbuf() { return d_out; }
    int size() const { return d_size; }
    void execute();

private:
    int d_size;
    gr_complex* d_in;
    gr_complex* d_out;
    void* d_plan; // fftwf_plan (FFTW types stay out of headers)
};

} // namespace bistatic
} // namespace gr

#endif
