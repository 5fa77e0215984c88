/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#include "multicit_kernel.h"

#include "fft_plan.h"
#include <volk/volk.h>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <deque>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace gr {
namespace bistatic {

/*
 * Design notes (why it is built this way)
 *
 * - Timeline. Half-segments of H = L/2 samples are the unit of statistics. The filter ("knot")
 *   j sits at the segment centre c_j = (2j+1)H and is estimated on half-segments 2j-1..2j+2,
 *   i.e. 2L samples, half a segment over each edge. Each sample's products are computed once
 *   (per half-segment) and reused by the two windows that contain it. Output between c_j and
 *   c_{j+1} uses w_j + alpha (w_{j+1} - w_j): the filter moves continuously, no steps at the
 *   segment edges. The interpolation moves in 64 steps per segment (|w_{j+1} - w_j| / 64 each,
 *   far below the noise), applied per FFT block (~1k samples): the interpolated spectra are
 *   recomputed only when the step changes.
 *
 * - Doppler taps. x[n-k] e^{j w_p n} = (x e^{j w_p .})[n-k] e^{j w_p k}: a column shifted in
 *   Doppler is a delayed copy of the modulated reference x_p = x e^{j w_p n}, up to a constant
 *   phase absorbed in the weight. So the problem is a multichannel FIR on Q = 2P+1 references
 *   x_p, and all correlations are cross-correlations between x_p and x_p' or s_m.
 *
 * - Correlations by FFT, exact. Per block of b samples, u_p = x_p[a-K+1 .. a+b-1] is
 *   transformed once (N_f >= b + 2K - 2, so no circular wrap for lags |m| < K). conj(U_p) U_p'
 *   and conj(U_p) V_m (V_m = FFT of the b surveillance samples, zero padded) are accumulated in
 *   the frequency domain; one inverse FFT per window gives the lags. The lag sums run over the
 *   whole of u, the Gram matrix over b rows only: the difference is K-1 head and tail products
 *   per entry, accumulated per block in O(K^2) by recursion. The Gram matrix is therefore
 *   exactly X^H X of the estimation rows (so a noise-free FIR channel is recovered exactly),
 *   at O(log N_f) per sample instead of O(K^2).
 *
 * - Filtering by overlap-save with the same block grid: sum_p U_p W_p, one inverse FFT per
 *   channel. W_p already carries the -1/N_f factor, so out = s + ifft.
 *
 * - Decimation d: the correlations are accumulated on every d-th block (contiguous runs of
 *   ~1k samples, 1/d of the samples). Contiguous runs keep the Gram matrix exact and the
 *   FFTs of the skipped blocks are saved; sample-strided sets would need K times more work
 *   for an exact Gram matrix (a Toeplitz shortcut on strided samples mismatches X^H s and
 *   limits the depth to ~10 log10(d K / N) dB).
 *
 * - Lead taps A. The surveillance may lead the reference (fractional delays spread a path
 *   over +-4 samples; cables). Rather than a second code path for negative lags, the reference
 *   is read as x'[n] = x[n+A] (A samples ahead of the surveillance) and the kernel runs with
 *   K+A causal lags of x'. Output and surveillance indices are unchanged (output n <-> input
 *   n); only the passthrough reads x itself, and the joint stream is complete A samples
 *   behind the surveillance (ready()). At end of stream
 *   the unknown x[N..N+A-1] are zeros (the last A outputs are cancelled with what is known).
 *
 * - Bad data. A block whose FFT DC bin (the sum of its samples) is not finite has a NaN/Inf
 *   (or overflows): its half-segment is marked bad, the windows containing it keep the
 *   previous filter. For filtering, non-finite reference samples are replaced by zero, so a
 *   NaN costs only the samples where the surveillance input itself is non-finite.
 */

namespace {
typedef std::complex<float> cf;
typedef std::complex<double> cd;
typedef Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic> MatXcd;
constexpr int interp_steps = 64; // filter interpolation steps per segment
// diagonal loading of the direct-path solve, fraction of the mean diagonal (see solve())
constexpr double direct_path_loading = 1e-2;

void fail(const std::string& param, const std::string& why)
{
    throw std::invalid_argument("multicit_canceller: " + param + " " + why);
}

typedef multicit_kernel::cshort cs;
constexpr float sc16_scale = 1.0f / 32768.0f;

// One channel of the caller's memory: sample i of the stream is p[i - first], complex float
// or (sc16) complex int16. The kernel keeps no copy of its look-ahead (0.5 s of every channel
// at the defaults: copying it into a ring of our own and back out was ~40 % of the
// canceller's time, perf on bench_kernels); int16 input halves that memory and its traffic.
struct view {
    const void* p = nullptr;
    int64_t first = 0;
    bool sc16 = false;
    // samples [i, i + n) into dst; those outside [0, end) (before the stream start, or past
    // the end of the stream) read as zero
    void read(int64_t i, int64_t n, int64_t end, cf* dst) const
    {
        const int64_t lo = std::max<int64_t>(i, 0), hi = std::min(i + n, end);
        if (hi <= lo) {
            std::fill(dst, dst + n, cf(0));
            return;
        }
        std::fill(dst, dst + (lo - i), cf(0));
        if (sc16)
            to_float(lo, hi - lo, dst + (lo - i));
        else
            std::memcpy(dst + (lo - i), at<cf>(lo), (hi - lo) * sizeof(cf));
        std::fill(dst + (hi - i), dst + n, cf(0));
    }
    // dst[0, n) = samples [i, i + n) + y[0, n)
    void add(int64_t i, int n, const cf* y, cf* dst) const
    {
        if (!sc16) {
            volk_32f_x2_add_32f((float*)dst, (const float*)at<cf>(i), (const float*)y, 2 * n);
            return;
        }
        const int16_t* s = reinterpret_cast<const int16_t*>(at<cs>(i));
        const float* yf = reinterpret_cast<const float*>(y);
        float* d = reinterpret_cast<float*>(dst);
        for (int k = 0; k < 2 * n; k++)
            d[k] = sc16_scale * (float)s[k] + yf[k];
    }
    void to_float(int64_t i, int64_t n, cf* dst) const
    {
        const int16_t* s = reinterpret_cast<const int16_t*>(at<cs>(i));
        float* d = reinterpret_cast<float*>(dst);
        for (int64_t k = 0; k < 2 * n; k++)
            d[k] = sc16_scale * (float)s[k];
    }
    // ask for samples [i, i + n) ahead of their use (those in the caller's memory)
    void prefetch(int64_t i, int64_t n, int64_t end) const
    {
        const size_t item = sc16 ? sizeof(cs) : sizeof(cf);
        const char* b = static_cast<const char*>(p);
        for (int64_t k = std::max(i, first); k < std::min(i + n, end); k += 64 / item)
            __builtin_prefetch(b + (k - first) * item, 0, 3);
    }
    template <typename T>
    const T* at(int64_t i) const
    {
        if (i < first)
            throw std::logic_error("multicit_kernel: sample " + std::to_string(i) +
                                   " is no longer in the caller's memory (starts at " +
                                   std::to_string(first) + ")");
        return static_cast<const T*>(p) + (i - first);
    }
};

bool finite(cf v) { return std::isfinite(v.real()) && std::isfinite(v.imag()); }

int next_pow2(int v)
{
    int p = 1;
    while (p < v)
        p <<= 1;
    return p;
}
} // namespace

struct half_stats {
    int64_t index = -1000; // half-segment index this slot holds
    bool bad = false;
    int blocks_used = 0;
    int64_t rows = 0;               // samples of the blocks used
    std::vector<double> s_energy;   // per element, sum |s|^2 over those samples
    std::vector<std::vector<cf>> auto_spec;  // pair (p<=p') -> sum conj(U_p) U_p'
    std::vector<std::vector<cf>> cross_spec; // (p, m) -> sum conj(U_p) V_m
    std::vector<MatXcd> corr;                // pair -> K x K head/tail corrections
};

struct knot {
    std::vector<cd> w;                        // (k + K p) + Q K m
    std::vector<std::vector<cf>> spec;        // (p, m): -FFT(w_p,m)/N_f
    std::vector<std::vector<cf>> dconj;       // conj(spec of the next knot - spec)
};

struct multicit_kernel::impl {
    int K, A, Q, M, Nf, H, nb, bl; // K = taps + lead taps (lags of x'), A = lead taps
    int64_t L;
    fft_plan fwd, fwd_s;
    fft_plan rev;
    std::vector<int> pair_p, pair_q; // pair list p <= p'
    // the caller's samples (absolute index; outside [0, in_count) read as zero)
    view x;
    std::vector<view> s;
    int64_t history; // samples before the newest the caller keeps (see push())
    int64_t in_count = 0, next_half = 0, next_out = 0, popped = 0, last_knot = -1;
    bool finished = false;
    bool tail_padded = false; // end of stream: x'[in_count-A .. in_count) read as zero
    half_stats stats[4];
    // the last filtered block, [stage_a, stage_a + stage_n): in stage when it did not fit in
    // the pop() request, else already in the caller's outputs
    int64_t stage_a = 0, stage_n = 0;
    std::vector<std::vector<cf>> stage;
    std::vector<cf*> stage_ptr, out_ptr; // per channel: into stage, into a pop()'s outputs
    std::vector<cf> stage_ref; // the reference passed through, x[stage_a ..)
    std::map<int64_t, knot> knots;
    std::deque<multicit_kernel::direct_path_estimate> direct; // not yet taken
    // work
    std::vector<std::vector<cf>> U, u; // per p, spectra and time samples
    std::vector<const cf*> Up;         // spectra in use (U[p], or fwd's buffer when Q = 1)
    std::vector<cf> tmp, acc, lin;
    std::vector<double> energy; // per element, of the block being accumulated
    // interpolated filter spectra (p, m) in use, for knot pair cached_j at step cached_step
    std::vector<std::vector<cf>> winterp;
    int64_t cached_j = -1, cached_step = -1;

    impl(int K_, int A_, int P, int M_, int H_)
        : K(K_),
          A(A_),
          Q(2 * P + 1),
          M(M_),
          Nf(K_ <= 64 ? 1024 : next_pow2(16 * K_)), // 1024: ~20 % faster than 2048 (measured)
          H(H_),
          L(2 * (int64_t)H_),
          fwd(Nf, true),
          fwd_s(Nf, true),
          rev(Nf, false)
    {
        const int B = Nf - 2 * K + 2;
        nb = (H + B - 1) / B;
        bl = (H + nb - 1) / nb;
        for (int p = 0; p < Q; p++)
            for (int q = p; q < Q; q++) {
                pair_p.push_back(p);
                pair_q.push_back(q);
            }
        // look-ahead 4H, one block being popped, the push granule, margin
        history = 4 * (int64_t)H + 4 * bl + 4 * K + A + (1 << 17);
        s.assign(M, view());
        stage.assign(M, std::vector<cf>(bl));
        for (auto& v : stage)
            stage_ptr.push_back(v.data());
        out_ptr.resize(M);
        stage_ref.resize(bl);
        lin.resize(Nf);
        U.assign(Q, std::vector<cf>(Nf));
        Up.assign(Q, nullptr);
        u.assign(Q, std::vector<cf>(Nf));
        tmp.resize(Nf);
        winterp.assign(Q * M, std::vector<cf>(Nf));
        acc.resize(Nf);
        for (auto& r : stats) {
            r.auto_spec.assign(pair_p.size(), std::vector<cf>(Nf));
            r.cross_spec.assign(Q * M, std::vector<cf>(Nf));
            r.corr.assign(pair_p.size(), MatXcd::Zero(K, K));
            r.s_energy.assign(M, 0.0);
        }
    }

    int doppler_index_to_p(int qi) const { return qi - (Q - 1) / 2; }

    // modulated reference x_p over [a-K+1, a+b), zero padded to Nf; returns false when the
    // sum of the samples (DC bin) is not finite. sanitize: zero the non-finite samples.
    bool load_reference(int64_t a, int b, bool sanitize, bool keep_time)
    {
        const int lu = b + K - 1;
        // x'[i] = x[i + A]
        if (Q > 1)
            x.read(a - (K - 1) + A, lu, in_count, lin.data());
        const cf* src = lin.data();
        bool ok = true;
        for (int qi = 0; qi < Q; qi++) {
            cf* in = fwd.get_inbuf();
            const int p = doppler_index_to_p(qi);
            if (p == 0) {
                x.read(a - (K - 1) + A, lu, in_count, in);
            } else {
                // phase from the absolute sample index (mod L) so it is continuous
                const int64_t n0 = a - (K - 1);
                const int64_t r = ((n0 % L) + L) % L;
                const double ph0 = 2.0 * M_PI * (double)p * (double)r / (double)L;
                lv_32fc_t phase(std::cos(ph0), std::sin(ph0));
                const double inc = 2.0 * M_PI * p / (double)L;
                const lv_32fc_t phase_inc(std::cos(inc), std::sin(inc));
                volk_32fc_s32fc_x2_rotator_32fc(in, src, phase_inc, &phase, lu);
            }
            if (sanitize)
                for (int i = 0; i < lu; i++)
                    if (!finite(in[i]))
                        in[i] = cf(0);
            std::fill(in + lu, in + Nf, cf(0));
            if (keep_time)
                std::memcpy(u[qi].data(), in, sizeof(cf) * lu);
            fwd.execute();
            if (Q > 1) {
                std::memcpy(U[qi].data(), fwd.get_outbuf(), sizeof(cf) * Nf);
                Up[qi] = U[qi].data();
            } else {
                Up[0] = fwd.get_outbuf(); // stays valid: surveillance uses fwd_s
            }
            if (!finite(Up[qi][0]))
                ok = false;
        }
        return ok;
    }

    // head/tail products: sum_j over rows t in [0,b) of conj(u_p[t+i]) u_q[t+i'] equals the
    // full lag sum minus these.
    void add_corrections(const cf* up, const cf* uq, int b, MatXcd& C)
    {
        const int lu = b + K - 1;
        for (int m = -(K - 1); m <= K - 1; m++) {
            const int i_lo = std::max(0, -m), i_hi = std::min(K - 1, K - 1 - m);
            const int jmin = std::max(0, -m), jmax = std::min(lu - 1, lu - 1 - m);
            // head: j in [jmin, i-1]
            cd h(0);
            int j = jmin;
            for (int i = i_lo; i <= i_hi; i++) {
                for (; j <= i - 1; j++)
                    h += cd(std::conj(up[j]) * uq[j + m]);
                C(i, i + m) += h;
            }
            // tail: j in [i+b, jmax]
            cd t(0);
            int jt = jmax;
            for (int i = i_hi; i >= i_lo; i--) {
                for (; jt >= i + b; jt--)
                    t += cd(std::conj(up[jt]) * uq[jt + m]);
                C(i, i + m) += t;
            }
        }
    }

    void accumulate(cf* dst, const cf* a, const cf* bconj)
    {
        // dst += a * conj(bconj)
        volk_32fc_x2_multiply_conjugate_32fc(tmp.data(), a, bconj, Nf);
        volk_32f_x2_add_32f((float*)dst, (const float*)dst, (const float*)tmp.data(), 2 * Nf);
    }

    void clear(half_stats& hs, int64_t h)
    {
        hs.index = h;
        hs.bad = false;
        hs.blocks_used = 0;
        hs.rows = 0;
        std::fill(hs.s_energy.begin(), hs.s_energy.end(), 0.0);
        for (auto& v : hs.auto_spec)
            std::fill(v.begin(), v.end(), cf(0));
        for (auto& v : hs.cross_spec)
            std::fill(v.begin(), v.end(), cf(0));
        for (auto& c : hs.corr)
            c.setZero();
    }

    void estimate_half(int64_t h, int64_t end, int decim)
    {
        half_stats& hs = stats[h & 3];
        clear(hs, h);
        for (int bi = 0; bi < nb; bi++) {
            const int64_t a = h * H + (int64_t)bi * bl;
            const int64_t e = std::min<int64_t>({ a + bl, (h + 1) * H, end });
            if (e <= a)
                break;
            if (((h * nb + bi) % decim) != 0)
                continue;
            const int b = (int)(e - a);
            energy.assign(M, 0.0);
            bool ok = load_reference(a, b, false, true);
            if (ok) {
                for (int pi = 0; pi < (int)pair_p.size(); pi++)
                    accumulate(hs.auto_spec[pi].data(),
                               Up[pair_q[pi]],
                               Up[pair_p[pi]]);
                for (int m = 0; m < M; m++) {
                    cf* in = fwd_s.get_inbuf();
                    s[m].read(a, b, in_count, in);
                    std::fill(in + b, in + Nf, cf(0));
                    // the surveillance energy, for the residual power of the direct-path
                    // estimate (Parseval after the FFT would cost as much)
                    double e = 0.0;
                    for (int i = 0; i < b; i++)
                        e += (double)std::norm(in[i]);
                    fwd_s.execute();
                    const cf* V = fwd_s.get_outbuf();
                    if (!finite(V[0])) {
                        ok = false;
                        break;
                    }
                    energy[m] = e;
                    for (int qi = 0; qi < Q; qi++)
                        accumulate(hs.cross_spec[qi * M + m].data(), V, Up[qi]);
                }
            }
            if (!ok) {
                hs.bad = true;
                continue;
            }
            for (int pi = 0; pi < (int)pair_p.size(); pi++)
                add_corrections(u[pair_p[pi]].data(), u[pair_q[pi]].data(), b, hs.corr[pi]);
            hs.blocks_used++;
            hs.rows += b;
            for (int m = 0; m < M; m++)
                hs.s_energy[m] += energy[m];
        }
    }

    // inverse FFT of a spectrum, scaled by 1/Nf
    void inverse(const std::vector<cf>& spec, std::vector<cf>& out)
    {
        std::memcpy(rev.get_inbuf(), spec.data(), sizeof(cf) * Nf);
        rev.execute();
        out.resize(Nf);
        const float sc = 1.0f / Nf;
        volk_32fc_s32fc_multiply_32fc(out.data(), rev.get_outbuf(), lv_32fc_t(sc, 0), Nf);
    }

    // returns false when the window holds no usable data (keep the previous filter)
    bool solve(int64_t j, double reg, knot& kn)
    {
        const int D = K * Q;
        bool bad = false;
        int used = 0;
        int64_t rows = 0;
        std::vector<double> esum(M, 0.0);
        std::vector<std::vector<cf>> asum(pair_p.size(), std::vector<cf>(Nf, cf(0)));
        std::vector<std::vector<cf>> csum(Q * M, std::vector<cf>(Nf, cf(0)));
        std::vector<MatXcd> corr(pair_p.size(), MatXcd::Zero(K, K));
        for (int64_t h = 2 * j - 1; h <= 2 * j + 2; h++) {
            if (h < 0)
                continue;
            const half_stats& hs = stats[h & 3];
            if (hs.index != h)
                continue; // not observed (stream start or end)
            if (hs.bad)
                bad = true;
            used += hs.blocks_used;
            rows += hs.rows;
            for (int m = 0; m < M; m++)
                esum[m] += hs.s_energy[m];
            for (size_t pi = 0; pi < pair_p.size(); pi++) {
                volk_32f_x2_add_32f((float*)asum[pi].data(),
                                    (const float*)asum[pi].data(),
                                    (const float*)hs.auto_spec[pi].data(),
                                    2 * Nf);
                corr[pi] += hs.corr[pi];
            }
            for (int c = 0; c < Q * M; c++)
                volk_32f_x2_add_32f((float*)csum[c].data(),
                                    (const float*)csum[c].data(),
                                    (const float*)hs.cross_spec[c].data(),
                                    2 * Nf);
        }
        if (bad || used == 0)
            return false;
        MatXcd R(D, D), r(D, M);
        std::vector<cf> lag;
        for (size_t pi = 0; pi < pair_p.size(); pi++) {
            const int p = pair_p[pi], q = pair_q[pi];
            inverse(asum[pi], lag);
            // G_{i,i'} = a[i'-i] - C(i,i'), i = K-1-k; R row (k,p), col (k',q)
            for (int i = 0; i < K; i++)
                for (int i2 = 0; i2 < K; i2++) {
                    const int m = i2 - i;
                    const cd g = cd(lag[(m + Nf) % Nf]) - corr[pi](i, i2);
                    const int row = (K - 1 - i) + K * p, col = (K - 1 - i2) + K * q;
                    R(row, col) = g;
                    R(col, row) = std::conj(g);
                }
        }
        for (int qi = 0; qi < Q; qi++)
            for (int m = 0; m < M; m++) {
                inverse(csum[qi * M + m], lag);
                for (int i = 0; i < K; i++)
                    r((K - 1 - i) + K * qi, m) = cd(lag[(Nf - i) % Nf]);
            }
        const double tr = R.diagonal().real().sum();
        if (!std::isfinite(tr) || !(tr > 0.0) || !r.allFinite())
            return false;
        // scale-invariant loading; a tiny floor keeps a rank-deficient R solvable
        const double mu = std::max(reg, 1e-12) * tr / D;
        const MatXcd R0 = R;
        R.diagonal().array() += mu;
        Eigen::LDLT<MatXcd> ldlt(R);
        MatXcd w = ldlt.solve(r);
        if (ldlt.info() != Eigen::Success || !w.allFinite())
            return false;
        kn.w.assign((size_t)D * M, cd(0));
        for (int m = 0; m < M; m++)
            for (int c = 0; c < D; c++)
                kn.w[c + (size_t)D * m] = w(c, m);
        // The direct-path coefficients come from a second, heavily loaded solve: with a
        // band-limited reference, the canceller's weights carry noise amplified up to
        // 1/(2 sqrt(mu)) along lag combinations outside the band, which a window of taps no
        // longer cancels. Loading shrinks every element's filter by the same operator
        // (R + mu' I)^-1 R, so a common delay profile stays common and the ratios between
        // elements are kept.
        MatXcd Rd = R0;
        Rd.diagonal().array() += direct_path_loading * tr / D;
        Eigen::LDLT<MatXcd> ldlt_d(Rd);
        const MatXcd wd = ldlt_d.solve(r);
        if (ldlt_d.info() == Eigen::Success && wd.allFinite())
            estimate_direct_path(j, R0, ldlt_d, r, w, wd, esum, rows);
        return true;
    }

    // see multicit_kernel::direct_path_estimate
    void estimate_direct_path(int64_t j,
                              const MatXcd& R0,
                              const Eigen::LDLT<MatXcd>& ldlt_d,
                              const MatXcd& r,
                              const MatXcd& w,
                              const MatXcd& wd,
                              const std::vector<double>& s_energy,
                              int64_t rows)
    {
        constexpr int half_width = 2;
        const int D = K * Q;
        const int p0 = (Q - 1) / 2 * K; // column offset of the zero-Doppler lags
        std::vector<double> pw(K, 0.0);
        for (int k = 0; k < K; k++)
            for (int m = 0; m < M; m++)
                pw[k] += std::norm(wd(p0 + k, m));
        const int k0 = (int)(std::max_element(pw.begin(), pw.end()) - pw.begin());
        if (!(pw[k0] > 0.0))
            return;
        const int lo = std::max(0, k0 - half_width), hi = std::min(K - 1, k0 + half_width);
        const int nw = hi - lo + 1;
        const MatXcd Rw = R0.block(p0 + lo, p0 + lo, nw, nw);
        const MatXcd Ww = wd.block(p0 + lo, 0, nw, M);
        const MatXcd G = Ww.adjoint() * Rw * Ww; // M x M, Hermitian
        Eigen::SelfAdjointEigenSolver<MatXcd> eig(G);
        if (eig.info() != Eigen::Success)
            return;
        Eigen::VectorXcd h = Ww * eig.eigenvectors().col(M - 1); // W = h b^T: W conj(b) ~ h
        if (!(std::abs(h(k0 - lo)) > 0.0))
            return;
        h /= h(k0 - lo);
        const cd hRh = (h.adjoint() * Rw * h)(0, 0);
        if (!(hRh.real() > 0.0))
            return;
        // b_m = q^H w_m, q = R h / (h^H R h) (zero outside the window)
        Eigen::VectorXcd q = Eigen::VectorXcd::Zero(D);
        q.segment(p0 + lo, nw) = Rw * h / hRh.real();
        // cov(wd) = sigma^2 S R S, S = (R + mu' I)^-1: var(b_m) = sigma^2 (S q)^H R (S q)
        const Eigen::VectorXcd Sq = ldlt_d.solve(q);
        const double qRq = std::max(0.0, (Sq.adjoint() * R0 * Sq)(0, 0).real());
        multicit_kernel::direct_path_estimate e;
        e.segment = j;
        e.centre_sample = (2 * j + 1) * (int64_t)H;
        e.lag_samples = k0 - A; // weight k is that of x'[n-k] = x[n-(k-A)]
        double frac = 0.0;
        if (k0 > 0 && k0 < K - 1) {
            const double a = pw[k0 - 1], b = pw[k0], c = pw[k0 + 1];
            const double den = a - 2 * b + c;
            if (den < 0.0)
                frac = std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
        }
        e.delay_samples = e.lag_samples + frac;
        for (int m = 0; m < M; m++) {
            const cd bm = (q.adjoint() * wd.col(m))(0, 0);
            // residual power |s - X w|^2 = |s|^2 - 2 Re(w^H r) + w^H R w
            const double res = s_energy[m] - 2.0 * (w.col(m).adjoint() * r.col(m))(0, 0).real() +
                               (w.col(m).adjoint() * R0 * w.col(m))(0, 0).real();
            const double sigma2 = std::max(res, 0.0) / (double)std::max<int64_t>(1, rows - D);
            const Eigen::VectorXcd dw = Ww.col(m) - h * bm;
            const double pred = (Ww.col(m).adjoint() * Rw * Ww.col(m))(0, 0).real();
            const double miss = (dw.adjoint() * Rw * dw)(0, 0).real();
            e.coefficients.push_back(cf(bm));
            e.std_error.push_back((float)std::sqrt(sigma2 * qRq));
            e.misfit.push_back(pred > 0.0 ? (float)std::clamp(miss / pred, 0.0, 1.0) : 1.0f);
        }
        direct.push_back(std::move(e));
    }

    void make_spectra(knot& kn)
    {
        const int D = K * Q;
        kn.spec.assign((size_t)Q * M, std::vector<cf>(Nf));
        for (int m = 0; m < M; m++)
            for (int qi = 0; qi < Q; qi++) {
                cf* in = fwd.get_inbuf();
                std::fill(in, in + Nf, cf(0));
                for (int k = 0; k < K; k++)
                    in[k] = cf(-kn.w[k + K * qi + (size_t)D * m] / (double)Nf);
                fwd.execute();
                std::memcpy(kn.spec[qi * M + m].data(), fwd.get_outbuf(), sizeof(cf) * Nf);
            }
    }

    // filter block [a, a+b) (inside [0, in_count)) with weights interpolated at the block
    // centre, into ref_out[0..b) (the passthrough) and surv_out[m][0..b)
    void filter_block(int64_t a, int b, cf* ref_out, cf* const* surv_out)
    {
        // the next block's samples were written ~0.5 s ago (the look-ahead) and are out of
        // the caches; each block starts a new page, where the hardware prefetcher stops:
        // ask for them while this block is transformed (chain CPU ~3 % less, perf showed the
        // final add waiting on its loads)
        x.prefetch(a + b - (K - 1) + A, b + K - 1, in_count);
        for (const view& v : s)
            v.prefetch(a + b, b, in_count);
        // x[a + i] = x'[a - A + i]: the samples loaded for the FFT already hold the
        // passthrough (taken before any sanitizing: the output reference is the input)
        const int64_t ofs = (K - 1) - A; // x'[a-K+1] is element 0 of the loaded samples
        if (load_reference(a, b, false, false)) {
            const cf* loaded = Q > 1 ? lin.data() : fwd.get_inbuf();
            std::memcpy(ref_out, loaded + ofs, sizeof(cf) * b);
        } else {
            x.read(a, b, in_count, ref_out);
            load_reference(a, b, true, false);
        }
        const double t = a + 0.5 * b;
        knot* k0;
        knot* k1 = nullptr; // with k1: between knots j0 and j0 + 1
        int64_t j0 = -1;
        double alpha = 0.0;
        if (t < H) {
            k0 = &knots.at(0);
        } else {
            const int64_t j = (int64_t)std::floor((t - H) / (double)L);
            k0 = &knots.at(j);
            auto it = knots.find(j + 1);
            if (it != knots.end()) {
                k1 = &it->second;
                j0 = j;
                alpha = (t - (double)((2 * j + 1) * H)) / (double)L;
            }
        }
        // The filter moves in interp_steps steps per segment (about every 10 blocks at the
        // defaults) rather than every block: a step is |w_{j+1} - w_j| / 64, far below the
        // noise for static clutter, and the interpolation pass is saved on most blocks.
        const int64_t step = std::lround(alpha * interp_steps);
        if (k1 && (j0 != cached_j || step != cached_step)) {
            if (k0->dconj.empty()) {
                // conj(W_{j+1} - W_j), once per filter pair, for a one-pass interpolation
                k0->dconj.assign(Q * M, std::vector<cf>(Nf));
                for (int c = 0; c < Q * M; c++)
                    for (int f = 0; f < Nf; f++)
                        k0->dconj[c][f] = std::conj(k1->spec[c][f] - k0->spec[c][f]);
            }
            const lv_32fc_t a((float)step / interp_steps, 0);
            for (int c = 0; c < Q * M; c++)
                volk_32fc_x2_s32fc_multiply_conjugate_add_32fc(
                    winterp[c].data(), k0->spec[c].data(), k0->dconj[c].data(), a, Nf);
            cached_j = j0;
            cached_step = step;
        }
        for (int m = 0; m < M; m++) {
            cf* sum = rev.get_inbuf();
            for (int qi = 0; qi < Q; qi++) {
                const cf* W = k1 ? winterp[qi * M + m].data() : k0->spec[qi * M + m].data();
                if (qi == 0) {
                    volk_32fc_x2_multiply_32fc(sum, Up[qi], W, Nf);
                } else {
                    volk_32fc_x2_multiply_32fc(tmp.data(), Up[qi], W, Nf);
                    volk_32f_x2_add_32f(
                        (float*)sum, (const float*)sum, (const float*)tmp.data(), 2 * Nf);
                }
            }
            rev.execute();
            s[m].add(a, b, rev.get_outbuf() + (K - 1), surv_out[m]);
        }
    }

    // samples where both x' (= x advanced by A) and the surveillance are known
    int64_t ready() const { return tail_padded ? in_count : std::max<int64_t>(0, in_count - A); }
    // outputs are final up to the centre of the newest filter (all, after finish)
    int64_t limit() const
    {
        if (finished)
            return in_count;
        return last_knot < 0 ? 0 : std::min(ready(), (2 * last_knot + 1) * (int64_t)H);
    }
    // oldest sample still needed (the passthrough reads x' A samples back)
    int64_t oldest() const { return std::min(popped, next_half * (int64_t)H) - (K - 1) - A; }

};

multicit_kernel::multicit_kernel(double sample_rate_hz,
                                 int num_surveillance,
                                 int taps,
                                 double cit_s,
                                 int doppler_taps,
                                 double regularization,
                                 int estimation_decimation,
                                 int lead_taps)
    : d_fs(sample_rate_hz),
      d_cit_s(cit_s),
      d_regularization(regularization),
      d_M(num_surveillance),
      d_K(taps),
      d_A(lead_taps),
      d_P(doppler_taps),
      d_decim(estimation_decimation)
{
    if (!(sample_rate_hz > 0.0) || !std::isfinite(sample_rate_hz))
        fail("sample_rate_hz", "must be a positive finite number, got " +
                                   std::to_string(sample_rate_hz));
    if (num_surveillance < 1)
        fail("num_surveillance", "must be >= 1, got " + std::to_string(num_surveillance));
    if (taps < 1)
        fail("taps", "(K) must be >= 1, got " + std::to_string(taps));
    if (taps > 4096)
        fail("taps", "(K) must be <= 4096, got " + std::to_string(taps));
    if (lead_taps < 0)
        fail("lead_taps", "(A) must be >= 0, got " + std::to_string(lead_taps));
    if (taps + lead_taps > 4096)
        fail("lead_taps", "(A) too large: taps + lead_taps must be <= 4096, got " +
                              std::to_string(taps + lead_taps));
    if (!(cit_s > 0.0) || !std::isfinite(cit_s))
        fail("cit_s", "(T_c) must be positive, got " + std::to_string(cit_s));
    if (doppler_taps < 0)
        fail("doppler_taps", "(P) must be >= 0, got " + std::to_string(doppler_taps));
    if (!(regularization >= 0.0) || !std::isfinite(regularization))
        fail("regularization", "must be finite and >= 0, got " + std::to_string(regularization));
    if (estimation_decimation < 1)
        fail("estimation_decimation",
             "must be >= 1, got " + std::to_string(estimation_decimation));
    const double Lf = cit_s * sample_rate_hz;
    if (Lf > 1e9)
        fail("cit_s", "is too long: T_c * sample_rate_hz must be <= 1e9 samples");
    const int H = std::max(1, (int)std::lround(Lf / 2.0));
    const int Kt = taps + lead_taps; // lags -lead_taps .. taps-1
    if (2 * H < 4 * Kt)
        fail("cit_s",
             "(T_c) must span at least 4*(taps+lead_taps) samples (T_c * sample_rate_hz = " +
                 std::to_string(Lf) + ", taps = " + std::to_string(taps) +
                 ", lead_taps = " + std::to_string(lead_taps) + ")");
    if (2 * doppler_taps + 1 > 2 * H / Kt)
        fail("doppler_taps",
             "(P) too large: 2P+1 Doppler copies need 2P+1 <= T_c*fs/(taps+lead_taps)");
    d_H = H;
    d.reset(new impl(Kt, lead_taps, doppler_taps, num_surveillance, H));
}

multicit_kernel::~multicit_kernel() = default;

void multicit_kernel::set_regularization(double regularization)
{
    if (!(regularization >= 0.0) || !std::isfinite(regularization))
        fail("regularization", "must be finite and >= 0, got " + std::to_string(regularization));
    d_regularization = regularization;
}

std::vector<multicit_kernel::cfloat> multicit_kernel::last_weights(int m) const
{
    std::vector<cfloat> w;
    if (d->knots.empty() || m < 0 || m >= d_M)
        return w;
    const knot& kn = d->knots.rbegin()->second;
    const int Kt = d->K, D = Kt * (2 * d_P + 1);
    for (int c = 0; c < D; c++) {
        // undo the e^{j w_p k} absorbed into the weight: report the weight of x'[n-k] e^{j w_p n}
        const int k = c % Kt, p = c / Kt - d_P;
        const double ph = -2.0 * M_PI * p * k / (double)d->L;
        w.push_back(cfloat(kn.w[c + (size_t)D * m] * std::polar(1.0, ph)));
    }
    return w;
}

std::vector<multicit_kernel::direct_path_estimate> multicit_kernel::take_direct_path_estimates()
{
    std::vector<direct_path_estimate> out(std::make_move_iterator(d->direct.begin()),
                                          std::make_move_iterator(d->direct.end()));
    d->direct.clear();
    return out;
}

size_t multicit_kernel::space() const
{
    const impl& I = *d;
    if (I.finished)
        return 0;
    return (size_t)(I.history - (I.in_count - I.oldest()));
}

void multicit_kernel::solve_knot(int64_t j)
{
    impl& I = *d;
    knot kn;
    if (I.solve(j, d_regularization, kn)) {
        d_knots_solved++;
    } else {
        d_knots_skipped++; // keep the previous filter (or none yet)
        if (!I.knots.empty())
            kn.w = I.knots.rbegin()->second.w;
        else
            kn.w.assign((size_t)I.K * (2 * d_P + 1) * d_M, 0.0);
    }
    I.make_spectra(kn);
    I.knots[j] = std::move(kn);
    I.last_knot = j;
}

size_t multicit_kernel::history_samples() const { return (size_t)d->history; }

template <typename T>
size_t multicit_kernel::push_typed(int64_t first,
                                   const T* reference,
                                   const T* const* surveillance,
                                   size_t count)
{
    impl& I = *d;
    const bool sc16 = std::is_same<T, cshort>::value;
    const int64_t end = first + (int64_t)count;
    const int64_t needed = std::max<int64_t>(0, I.in_count - I.history);
    if (first > needed || end < I.in_count)
        throw std::logic_error("multicit_kernel: push() must cover samples " +
                               std::to_string(needed) + " .. " +
                               std::to_string(I.in_count) + ", got " + std::to_string(first) +
                               " .. " + std::to_string(end));
    if (I.in_count > 0 && sc16 != I.x.sc16)
        throw std::logic_error("multicit_kernel: push() changed the input type mid-stream");
    const size_t n = std::min((size_t)(end - I.in_count), space());
    if (I.finished && n > 0)
        throw std::logic_error("multicit_kernel: new samples after finish()");
    I.x = { reference, first, sc16 };
    for (int m = 0; m < d_M; m++)
        I.s[m] = { surveillance[m], first, sc16 };
    I.in_count += (int64_t)n;
    estimate_complete_halves();
    return n;
}

size_t multicit_kernel::push(int64_t first,
                             const cfloat* reference,
                             const cfloat* const* surveillance,
                             size_t count)
{
    return push_typed(first, reference, surveillance, count);
}

size_t multicit_kernel::push(int64_t first,
                             const cshort* reference,
                             const cshort* const* surveillance,
                             size_t count)
{
    return push_typed(first, reference, surveillance, count);
}

void multicit_kernel::estimate_complete_halves()
{
    impl& I = *d;
    while (I.ready() >= (I.next_half + 1) * (int64_t)d_H) {
        const int64_t h = I.next_half;
        I.estimate_half(h, I.ready(), d_decim);
        I.next_half++;
        if (h >= 2 && (h % 2) == 0)
            solve_knot((h - 2) / 2); // knot j uses half-segments 2j-1 .. 2j+2
    }
}

void multicit_kernel::finish()
{
    impl& I = *d;
    if (I.finished)
        return;
    I.tail_padded = true; // the reference after the end is unknown: it reads as zero
    estimate_complete_halves(); // the last A samples may complete a half-segment
    if (I.in_count > I.next_half * (int64_t)d_H) {
        I.estimate_half(I.next_half, I.in_count, d_decim);
        I.next_half++;
    }
    // every knot whose window has started gets a filter from the data it has
    for (int64_t j = I.last_knot + 1; I.in_count > 0 && (2 * j - 1) * (int64_t)d_H < I.in_count;
         j++)
        solve_knot(j);
    I.finished = true;
}

size_t multicit_kernel::available() const { return (size_t)(d->limit() - d->popped); }

void multicit_kernel::pop(cfloat* reference_out, cfloat* const* surveillance_out, size_t n)
{
    impl& I = *d;
    if (n > available())
        throw std::logic_error("multicit_kernel: pop() beyond available()");
    size_t done = 0;
    while (done < n) {
        if (I.popped >= I.stage_a + I.stage_n) {
            // filter the next block of the grid (blocks never straddle a half-segment),
            // straight into the outputs when it fits, else into the stage
            const int64_t a = I.next_out, hh = a / d_H;
            const int64_t e = std::min<int64_t>({ a + I.bl, (hh + 1) * d_H, I.limit() });
            const int b = (int)(e - a);
            I.next_out = e;
            I.stage_a = a;
            I.stage_n = b;
            if ((size_t)b <= n - done) {
                for (int m = 0; m < d_M; m++)
                    I.out_ptr[m] = surveillance_out[m] + done;
                I.filter_block(a, b, reference_out ? reference_out + done : I.stage_ref.data(),
                               I.out_ptr.data());
                done += b;
                I.popped += b;
                continue;
            }
            I.filter_block(a, b, I.stage_ref.data(), I.stage_ptr.data());
        }
        const size_t off = (size_t)(I.popped - I.stage_a);
        const size_t c = std::min<size_t>(n - done, (size_t)I.stage_n - off);
        for (int m = 0; m < d_M; m++)
            std::memcpy(surveillance_out[m] + done, I.stage[m].data() + off, c * sizeof(cfloat));
        if (reference_out)
            std::memcpy(reference_out + done, I.stage_ref.data() + off, c * sizeof(cfloat));
        done += c;
        I.popped += c;
    }
    // filters older than the one at or before the next block are no longer needed
    const int64_t j_needed = I.next_out < d_H ? 0 : (I.next_out - d_H) / I.L;
    while (!I.knots.empty() && I.knots.begin()->first < j_needed &&
           I.knots.size() > 2)
        I.knots.erase(I.knots.begin());
}

void multicit_kernel::process_all(const std::vector<cfloat>& reference,
                                  const std::vector<std::vector<cfloat>>& surveillance,
                                  std::vector<std::vector<cfloat>>& cleaned)
{
    if ((int)surveillance.size() != d_M)
        throw std::invalid_argument("multicit_kernel: process_all needs num_surveillance channels");
    const size_t n = reference.size();
    for (auto& v : surveillance)
        if (v.size() != n)
            throw std::invalid_argument("multicit_kernel: channel lengths differ");
    cleaned.assign(d_M, std::vector<cfloat>(n));
    std::vector<const cfloat*> in(d_M);
    std::vector<cfloat*> out(d_M);
    for (int m = 0; m < d_M; m++)
        in[m] = surveillance[m].data();
    size_t done = 0, pos = 0;
    const size_t chunk = 1 << 16; // streamed as a block would see it
    while (pos < n || done < n) {
        if (pos < n) {
            pos += push(0, reference.data(), in.data(), std::min(n, pos + chunk));
            if (pos == n)
                finish();
        }
        const size_t a = available();
        for (int m = 0; m < d_M; m++)
            out[m] = cleaned[m].data() + done;
        pop(nullptr, out.data(), a);
        done += a;
        if (pos == n && available() == 0)
            break;
    }
}

} // namespace bistatic
} // namespace gr
