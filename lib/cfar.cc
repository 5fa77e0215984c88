/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "cfar.h"
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace gr {
namespace bistatic {

namespace {
[[noreturn]] void bad(const std::string& name, const std::string& why)
{
    throw std::invalid_argument("caf_detector: " + name + " " + why);
}
} // namespace

cfar::cfar(int half_bins,
           double bin_hz,
           int oversample,
           double gamma,
           int cells,
           int guard,
           double min_doppler_hz,
           int censor)
    : d_half_bins(half_bins), d_bin_hz(bin_hz), d_oversample(oversample), d_cells(cells),
      d_guard(guard), d_censor(censor)
{
    if (half_bins < 1)
        bad("max_doppler_hz", "must give at least one bin each side of 0 Hz");
    if (!(bin_hz > 0))
        bad("window_s", "must be positive");
    if (oversample < 1)
        bad("oversample", "must be >= 1");
    if (cells < 1)
        bad("cfar_cells", "must be >= 1 (P cells each side)");
    if (guard < 0 || guard >= cells)
        bad("guard_cells", "must be in 0..cfar_cells-1");
    if (censor < 0 || censor >= 2 * (cells - guard))
        bad("censor_cells", "must be in 0..2*(cfar_cells - guard_cells)-1");
    d_neighbours.reserve(2 * cells);
    set_gamma(gamma);
    set_min_doppler_hz(min_doppler_hz);
}

void cfar::set_gamma(double gamma)
{
    if (!(std::isfinite(gamma) && gamma > 1.0))
        bad("gamma", "must be > 1 (the paper's scaling factor)");
    // the cell is in its own sum: gamma >= N_k could never detect anything
    const int n = 1 + 2 * (d_cells - d_guard) - d_censor;
    if (gamma >= n)
        bad("gamma", "must be < 1 + 2*(cfar_cells - guard_cells) - censor_cells = " +
                         std::to_string(n) + " (the cell is in its own sum)");
    d_gamma = gamma;
}

void cfar::set_min_doppler_hz(double min_doppler_hz)
{
    if (!(std::isfinite(min_doppler_hz) && min_doppler_hz >= 0))
        bad("min_doppler_hz", "must be >= 0");
    if (min_doppler_hz > d_half_bins * d_bin_hz)
        bad("min_doppler_hz", "must not exceed max_doppler_hz (notch covers the whole span)");
    d_min_doppler_hz = min_doppler_hz;
}

bool cfar::in_notch_hz(double doppler_hz) const
{
    return std::abs(doppler_hz) < d_min_doppler_hz - 1e-9;
}

bool cfar::in_notch(int k) const { return in_notch_hz(bin_doppler_hz(k)); }

double cfar::threshold(const float* coarse, int k) const
{
    const int nb = num_bins();
    auto& nbr = d_neighbours;
    nbr.clear();
    for (int p = d_guard + 1; p <= d_cells; p++) {
        for (int kk : { k - p, k + p }) {
            if (kk < 0 || kk >= nb || in_notch(kk))
                continue;
            nbr.push_back(coarse[kk]);
        }
    }
    // drop the largest `censor` neighbours (keep at least one)
    const size_t keep = nbr.size() > (size_t)d_censor ? nbr.size() - d_censor
                                                      : std::min<size_t>(1, nbr.size());
    if (keep < nbr.size())
        std::nth_element(nbr.begin(), nbr.begin() + keep, nbr.end());
    double sum = coarse[k];
    for (size_t i = 0; i < keep; i++)
        sum += nbr[i];
    return d_gamma * sum / (double)(1 + keep);
}

double cfar::parabolic_log(const float* x, int n, int j, double* peak)
{
    const auto lg = [](float v) { return std::log(std::max((double)v, 1e-300)); };
    if (j <= 0 || j >= n - 1) {
        *peak = x[j];
        return 0.0;
    }
    const double a = lg(x[j - 1]), b = lg(x[j]), c = lg(x[j + 1]);
    const double den = a - 2 * b + c;
    if (!(den < 0)) {
        *peak = x[j];
        return 0.0;
    }
    const double delta = std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
    *peak = std::exp(b - 0.25 * (a - c) * delta);
    return delta;
}

void cfar::refine(const float* coarse, const float* fine, int k, cfar_detection& d) const
{
    if (fine == nullptr || d_oversample == 1) {
        double pk;
        const double delta = parabolic_log(coarse, num_bins(), k, &pk);
        d.doppler_hz = (k + delta - d_half_bins) * d_bin_hz;
        d.magnitude = pk;
        d.fine_index = k * d_oversample;
        return;
    }
    const int nf = 2 * d_oversample * d_half_bins + 1;
    const int jc = k * d_oversample;
    int jb = jc;
    for (int j = std::max(0, jc - d_oversample + 1);
         j <= std::min(nf - 1, jc + d_oversample - 1);
         j++)
        if (fine[j] > fine[jb])
            jb = j;
    double pk;
    const double delta = parabolic_log(fine, nf, jb, &pk);
    d.doppler_hz = ((jb + delta) / d_oversample - d_half_bins) * d_bin_hz;
    d.magnitude = pk;
    d.fine_index = jb;
}

bool cfar::detect(const float* coarse,
                  const std::vector<const float*>& fine,
                  std::vector<cfar_detection>& detections,
                  cfar_detection& baseline) const
{
    detections.clear();
    const int nb = num_bins();
    std::vector<float> pw;
    pw.reserve(nb);
    std::vector<int> outside; // bins outside the notch, the baseline's candidates
    outside.reserve(nb);
    for (int k = 0; k < nb; k++) {
        if (in_notch(k))
            continue;
        pw.push_back(coarse[k] * coarse[k]);
        outside.push_back(k);
    }
    if (outside.empty())
        return false;
    std::nth_element(pw.begin(), pw.begin() + pw.size() / 2, pw.end());
    const double median_pw = std::max((double)pw[pw.size() / 2], 1e-300);
    const auto fine_of = [&](int k) -> const float* {
        return fine.empty() ? nullptr : fine[k];
    };
    const auto snr = [&](double mag) { return 10 * std::log10(mag * mag / median_pw); };

    // A bin next to the notch holds the skirt of whatever lies inside it (the canceller's
    // residue, an echo slower than min_doppler_hz): its refined peak then falls inside the
    // notch, and it is that lobe, not an echo outside, so it is not reported.
    for (int k = 1; k < nb - 1; k++) {
        if (in_notch(k))
            continue;
        const float x = coarse[k];
        if (!(x > coarse[k - 1] && x >= coarse[k + 1]))
            continue;
        const double beta = threshold(coarse, k);
        if (x < beta)
            continue;
        cfar_detection d;
        d.bin = k;
        d.threshold = beta;
        refine(coarse, fine_of(k), k, d);
        if (in_notch_hz(d.doppler_hz))
            continue;
        d.snr_db = snr(d.magnitude);
        detections.push_back(d);
    }
    // the baseline: the highest bin whose refined peak is outside the notch
    std::stable_sort(outside.begin(), outside.end(), [&](int a, int b) {
        return coarse[a] > coarse[b];
    });
    for (int k : outside) {
        baseline = cfar_detection();
        baseline.bin = k;
        refine(coarse, fine_of(k), k, baseline);
        if (in_notch_hz(baseline.doppler_hz))
            continue;
        baseline.threshold = threshold(coarse, k);
        baseline.snr_db = snr(baseline.magnitude);
        return true;
    }
    return false;
}

} // namespace bistatic
} // namespace gr
