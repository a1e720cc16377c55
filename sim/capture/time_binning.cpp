#include "sim/capture/time_binning.h"

#include <algorithm>
#include <cmath>

namespace photongate::sim {

BinKernel::BinKernel(const PulseProfile& pulse, const GateConfig& gate)
    : bin_s_(gate.delta_s), pulse_(pulse), n_bins_(gate.n_bins) {
    // Node spacing at most a quarter of the bin and of the pulse's standard deviation; past 64
    // nodes a bin, exact binning without nodes.
    const double sigma = std::max(pulse.stddev_s(), 1e-15);
    const double nodes_per_bin = std::ceil(4.0 * gate.delta_s / sigma);
    exact_ = nodes_per_bin > 64.0;
    s_ = int(std::clamp(nodes_per_bin, 4.0, 64.0));
    node_s_ = gate.delta_s / s_;
    const double lo = pulse.support_lo_s(), hi = pulse.support_hi_s();
    m_lo_ = int(std::floor(lo / node_s_)) - s_ - 1;
    m_hi_ = int(std::ceil(hi / node_s_)) + 1;
    k_.resize(size_t(m_hi_ - m_lo_ + 1));
    for (int m = m_lo_; m <= m_hi_; ++m)
        k_[size_t(m - m_lo_)] = pulse.cdf((m + s_) * node_s_) - pulse.cdf(m * node_s_);
    // Polyphase copy: for each residue r, the n with m = n·S + r in [m_lo, m_hi].
    auto floor_div = [](int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
    phase_start_.resize(size_t(s_)), phase_lo_.resize(size_t(s_)), phase_size_.resize(size_t(s_));
    for (int r = 0; r < s_; ++r) {
        const int n_lo = floor_div(m_lo_ - r + s_ - 1, s_), n_hi = floor_div(m_hi_ - r, s_);
        phase_start_[size_t(r)] = phase_.size();
        phase_lo_[size_t(r)] = n_lo;
        phase_size_[size_t(r)] = std::max(0, n_hi - n_lo + 1);
        for (int n = n_lo; n <= n_hi; ++n) phase_.push_back(k_[size_t(n * s_ + r - m_lo_)]);
    }
    // Nodes whose pulse can overlap [0, n_bins·Δ): τ + hi > 0 and τ + lo < n_bins·Δ.
    j_min_ = int64_t(std::floor(-hi / node_s_)) - 1;
    j_max_ = int64_t(std::ceil((gate.n_bins * gate.delta_s - lo) / node_s_)) + 1;
}

ImpulseHistogram::ImpulseHistogram(const BinKernel* kernel) {
    reset(kernel);
}

void ImpulseHistogram::reset(const BinKernel* kernel) {
    kernel_ = kernel;
    if (!kernel) return;
    exact_ = kernel->exact();
    node_s_ = kernel->node_spacing_s();
    // One spare node on each side for the quadratic split.
    j_min_ = kernel->j_min() - 1;
    // Exact binning deposits straight into the bins: no node array.
    nodes_ = ZeroPagedArray(exact_ ? 4 : size_t(kernel->j_max() - kernel->j_min() + 4));
    bins_ = ZeroPagedArray(kernel->n_bins());
    lo_ = SIZE_MAX, hi_ = 0;
    bin_lo_ = SIZE_MAX, bin_hi_ = 0;
}

void ImpulseHistogram::deposit_exact(double tau_s, double n) {
    const BinKernel& K = *kernel_;
    const double d = K.bin_s();
    const PulseProfile& pulse = K.pulse();
    // Outside the gate (or not a number): nothing to add, as on the node path.
    if (!(tau_s + pulse.support_hi_s() > 0.0) ||
        !(tau_s + pulse.support_lo_s() < double(K.n_bins()) * d))
        return;
    const int64_t k0 =
        std::max<int64_t>(0, int64_t(std::floor((tau_s + pulse.support_lo_s()) / d)));
    const int64_t k1 = std::min<int64_t>(int64_t(K.n_bins()) - 1,
                                         int64_t(std::floor((tau_s + pulse.support_hi_s()) / d)));
    if (k0 > k1) return;
    double below = pulse.cdf(double(k0) * d - tau_s);
    for (int64_t k = k0; k <= k1; ++k) {
        const double upto = pulse.cdf(double(k + 1) * d - tau_s);
        bins_[size_t(k)] += n * (upto - below);
        below = upto;
    }
    bin_lo_ = std::min(bin_lo_, size_t(k0));
    bin_hi_ = std::max(bin_hi_, size_t(k1));
}

bool ImpulseHistogram::bin_and_clear(uint32_t& first, std::vector<float>& values, double trim) {
    values.clear();
    if (empty()) return false;
    const BinKernel& K = *kernel_;
    const int S = K.oversample();
    const int64_t n_bins = K.n_bins();
    int64_t k_first = n_bins, k_last = -1;
    if (bin_lo_ <= bin_hi_) k_first = int64_t(bin_lo_), k_last = int64_t(bin_hi_);
    bin_lo_ = SIZE_MAX, bin_hi_ = 0;
    for (size_t j = lo_; j <= hi_; ++j) {
        const double h = nodes_[j];
        if (h == 0.0) continue;
        nodes_[j] = 0.0;
        const int64_t jg = int64_t(j) + j_min_;
        // Bins k = base + n with m = k·S − jg = n·S + r in [m_lo, m_hi], r = −jg mod S.
        const int r = int(((-jg) % S + S) % S);
        const int64_t base = (jg + r) / S;
        const int64_t n_lo = K.phase_lo(r);
        int64_t k0 = base + n_lo, k1 = base + n_lo + K.phase_size(r) - 1;
        k0 = std::max<int64_t>(k0, 0);
        k1 = std::min<int64_t>(k1, n_bins - 1);
        if (k0 > k1) continue;  // the node's pulse misses the gate
        const double* __restrict kernel = K.phase(r) + (k0 - base - n_lo);
        double* __restrict bins = bins_.data() + k0;
        for (int64_t i = 0; i <= k1 - k0; ++i) bins[i] += h * kernel[i];
        k_first = std::min(k_first, k0), k_last = std::max(k_last, k1);
    }
    if (lo_ <= hi_) nodes_.cleared(lo_, hi_);
    lo_ = SIZE_MAX, hi_ = 0;
    if (k_last < 0) return false;
    // Trim to the bins that are non-zero in float.
    int64_t a = k_first, b = k_last;
    while (a <= b && float(bins_[size_t(a)]) <= 0.0f) bins_[size_t(a++)] = 0.0;
    while (b >= a && float(bins_[size_t(b)]) <= 0.0f) bins_[size_t(b--)] = 0.0;
    // The tails: at most `trim` expected counts dropped at each end, and at most 1e-6 of the
    // span's sum (a dim pixel keeps its relative accuracy).
    if (trim > 0.0) {
        double sum = 0.0;
        for (int64_t k = a; k <= b; ++k) sum += std::max(0.0, bins_[size_t(k)]);
        trim = std::min(trim, 1e-6 * sum);
    }
    for (double dropped = 0.0; a <= b && dropped + std::max(0.0, bins_[size_t(a)]) <= trim;)
        dropped += std::max(0.0, bins_[size_t(a)]), bins_[size_t(a++)] = 0.0;
    for (double dropped = 0.0; b >= a && dropped + std::max(0.0, bins_[size_t(b)]) <= trim;)
        dropped += std::max(0.0, bins_[size_t(b)]), bins_[size_t(b--)] = 0.0;
    for (int64_t k = a; k <= b; ++k) {
        values.push_back(float(std::max(0.0, bins_[size_t(k)])));
        bins_[size_t(k)] = 0.0;
    }
    for (int64_t k = k_first; k < a; ++k) bins_[size_t(k)] = 0.0;
    for (int64_t k = b + 1; k <= k_last; ++k) bins_[size_t(k)] = 0.0;
    bins_.cleared(size_t(k_first), size_t(k_last));
    first = uint32_t(a);
    return !values.empty();
}

}  // namespace photongate::sim
