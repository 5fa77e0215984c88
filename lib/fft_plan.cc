/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "fft_plan.h"
#include <gnuradio/fft/fft.h>
#include <fftw3.h>
#include <cstdlib>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>

namespace gr {
namespace bistatic {

fft_plan::fft_plan(int size, bool forward) : d_size(size), d_in(nullptr), d_out(nullptr)
{
    if (size < 1)
        throw std::invalid_argument("fft_plan: size must be >= 1, got " + std::to_string(size));
    std::lock_guard<std::mutex> lock(gr::fft::planner::mutex());
    d_in = static_cast<gr_complex*>(fftwf_malloc(sizeof(gr_complex) * size));
    d_out = static_cast<gr_complex*>(fftwf_malloc(sizeof(gr_complex) * size));
    if (!d_in || !d_out) {
        fftwf_free(d_in);
        fftwf_free(d_out);
        throw std::bad_alloc();
    }
    // FFTW_ESTIMATE uses wisdom of any rigour: set the process's wisdom (GNU Radio's FFT
    // blocks import ~/.gr_fftw_wisdom) aside while planning, then put it back
    char* wisdom = fftwf_export_wisdom_to_string();
    fftwf_forget_wisdom();
#ifdef FFTW3F_THREADS
    // the thread count is global planner state, left by whoever planned last
    fftwf_init_threads();
    fftwf_plan_with_nthreads(1);
#endif
    d_plan = fftwf_plan_dft_1d(size,
                               reinterpret_cast<fftwf_complex*>(d_in),
                               reinterpret_cast<fftwf_complex*>(d_out),
                               forward ? FFTW_FORWARD : FFTW_BACKWARD,
                               FFTW_ESTIMATE);
    fftwf_forget_wisdom();
    if (wisdom) {
        fftwf_import_wisdom_from_string(wisdom);
        std::free(wisdom); // malloc-allocated (FFTW manual, 4.7.2)
    }
    if (!d_plan) {
        fftwf_free(d_in);
        fftwf_free(d_out);
        throw std::runtime_error("fft_plan: FFTW could not plan size " + std::to_string(size));
    }
}

fft_plan::~fft_plan()
{
    {
        std::lock_guard<std::mutex> lock(gr::fft::planner::mutex());
        fftwf_destroy_plan(static_cast<fftwf_plan>(d_plan));
    }
    fftwf_free(d_in);
    fftwf_free(d_out);
}

void fft_plan::execute() { fftwf_execute(static_cast<fftwf_plan>(d_plan)); }

} // namespace bistatic
} // namespace gr
