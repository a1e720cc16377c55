// From photon arrival times to fractional counts per gate bin. Each gathered photon deposits
// its expected count at its arrival time τ (relative to the gate start) onto a fine grid of
// nodes (spacing δ = Δ/S, S chosen so that δ ≤ Δ/4 and δ ≤ σ_pulse/4). The deposit is split
// over the three nearest nodes with the quadratic (Lagrange) weights
//   w₋ = f(f−1)/2, w₀ = 1 − f², w₊ = f(f+1)/2,  f ∈ [−½, ½) the offset from the nearest node,
// which keep the count, the mean and the variance of the arrival time exactly (a linear split
// would add f(1−f)·δ² of variance, a phase-dependent bias). The pulse profile is then
// integrated over every bin for every node:
//   counts[k] = Σ_j h_j · (F((k+1)Δ − τ_j) − F(kΔ − τ_j)),
// F the pulse CDF, which depends only on m = k·S − j, so the kernel is one table per run.
// Negative outer weights can leave a bin below zero by ~1e-12 of the peak in the far tails;
// such bins are stored as 0.
// Bins wider than 16 pulse standard deviations would need more than 64 nodes a bin (the node
// array spans the whole gate: a 3 ms gate would hold 10⁷–10⁸ of them). There each deposit is
// integrated over the one to three bins its pulse reaches, exactly:
//   counts[k] += n · (F((k+1)Δ − τ) − F(kΔ − τ)),
// with no node grid (BinKernel::exact()).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sim/capture/gate.h"
#include "sim/core/zero_pages.h"
#include "sim/scanner/pulse.h"

namespace photongate::sim {

class BinKernel {
  public:
    BinKernel() = default;
    BinKernel(const PulseProfile& pulse, const GateConfig& gate);
    int oversample() const { return s_; }
    // Bins more than 16 pulse standard deviations wide: deposits are binned exactly, no nodes.
    bool exact() const { return exact_; }
    double bin_s() const { return bin_s_; }
    const PulseProfile& pulse() const { return pulse_; }
    double node_spacing_s() const { return node_s_; }
    // K[m] for m in [m_lo, m_hi].
    int m_lo() const { return m_lo_; }
    int m_hi() const { return m_hi_; }
    double operator()(int m) const { return k_[size_t(m - m_lo_)]; }
    // The same values by residue r = m mod S, contiguous in n = (m − r)/S for n in
    // [phase_lo(r), phase_lo(r) + phase_size(r)): a node's contributions to consecutive bins are
    // one phase read in order (the binning loop; bins k = (jg + r)/S + n for r = −jg mod S).
    const double* phase(int r) const { return phase_.data() + phase_start_[size_t(r)]; }
    int phase_lo(int r) const { return phase_lo_[size_t(r)]; }
    int phase_size(int r) const { return phase_size_[size_t(r)]; }
    uint32_t n_bins() const { return n_bins_; }
    // Node index range that can reach the gate: [j_min, j_max].
    int64_t j_min() const { return j_min_; }
    int64_t j_max() const { return j_max_; }

  private:
    int s_ = 4;
    bool exact_ = false;
    double bin_s_ = 0;
    PulseProfile pulse_;
    double node_s_ = 0;
    int m_lo_ = 0, m_hi_ = 0;
    std::vector<double> k_;
    std::vector<double> phase_;
    std::vector<size_t> phase_start_;
    std::vector<int> phase_lo_, phase_size_;
    uint32_t n_bins_ = 0;
    int64_t j_min_ = 0, j_max_ = 0;
};

// One pixel's arrivals on the node grid, then its binned counts. Reused pixel after pixel
// (clearing touches only what was deposited). The node grid and the bins are zero-paged
// (ZeroPagedArray): memory follows the span a pixel's arrivals reach, not the gate's length, so a
// 10⁷-bin gate costs tens of megabytes a worker, not gigabytes. Not thread-safe: one per worker.
class ImpulseHistogram {
  public:
    explicit ImpulseHistogram(const BinKernel* kernel = nullptr);
    void reset(const BinKernel* kernel);
    // reset() only when the kernel changes: a histogram is left cleared by bin_and_clear(), so
    // reusing it costs nothing.
    void use(const BinKernel* kernel) {
        if (kernel != kernel_) reset(kernel);
    }
    // An expected count n arriving at tau_s after the gate start.
    void deposit(double tau_s, double n) {
        if (exact_) [[unlikely]] {
            deposit_exact(tau_s, n);
            return;
        }
        const double x = tau_s / node_s_ - double(j_min_);
        if (!(x >= 1.0) || x >= double(nodes_.size() - 2)) return;  // cannot reach the gate
        const double jr = std::floor(x + 0.5);
        const size_t j = size_t(jr);
        const double f = x - jr;
        nodes_[j - 1] += 0.5 * f * (f - 1.0) * n;
        nodes_[j] += (1.0 - f * f) * n;
        nodes_[j + 1] += 0.5 * f * (f + 1.0) * n;
        lo_ = std::min(lo_, j - 1);
        hi_ = std::max(hi_, j + 1);
    }
    // Gate bins [lo, hi) to add expected counts to directly, for a caller that has integrated
    // the pulse over the bins itself (the atmosphere's regular grid: AtmosphereSolver).
    double* bins_to_add(size_t lo, size_t hi) {
        bin_lo_ = std::min(bin_lo_, lo);
        bin_hi_ = std::max(bin_hi_, hi - 1);
        return bins_.data();
    }
    bool empty() const { return lo_ > hi_ && bin_lo_ > bin_hi_; }
    // Integrates the pulse over the bins. Writes the bins [first, first + values.size()) that
    // hold non-zero counts to (first, values) and returns false if none does. Then clears.
    // `trim`: each end of the span is shortened while the bins dropped there sum to at most
    // `trim` expected counts and 1e-6 of the span's sum (the pulse's far tails; a Poisson
    // detector's probabilities move by at most that much).
    bool bin_and_clear(uint32_t& first, std::vector<float>& values, double trim = 0.0);

  private:
    void deposit_exact(double tau_s, double n);

    const BinKernel* kernel_ = nullptr;
    bool exact_ = false;
    double node_s_ = 1.0;
    int64_t j_min_ = 0;
    ZeroPagedArray nodes_;
    ZeroPagedArray bins_;
    size_t lo_ = SIZE_MAX, hi_ = 0;
    size_t bin_lo_ = SIZE_MAX, bin_hi_ = 0;  // bins add_to_bin touched
};

}  // namespace photongate::sim
