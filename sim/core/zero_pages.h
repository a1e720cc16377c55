// An array of doubles that reads as zero until written and costs memory only where it has been
// written since it was last given back. It is backed by anonymous pages that the kernel commits
// on first write; an untouched page costs address space, not memory. A long gate's node grid
// (10⁷ bins at 4–64 nodes a bin: 0.3–5 GB) is therefore as cheap as the part of it one pixel's
// arrivals reach.
//
// The contract with the owner: between uses every element is zero. The owner writes a span,
// reads it, sets it back to zero and reports it with cleared(lo, hi). The pages of the reported
// spans stay committed (re-use is free) until they exceed the budget; then they are given back
// to the kernel (madvise(MADV_DONTNEED): they read as zero again), so the resident part stays
// below budget + the largest single span, however long the array and however many spans. A
// span larger than the budget on its own stays committed alone (the others are given back).
// Pages are given back whole: when cleared() is called, no element anywhere in the array may
// hold live data (the owner's spans are all zero again).
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace photongate::sim {

class ZeroPagedArray {
  public:
    // Pages kept committed across spans before they are given back: 16 MiB.
    static constexpr size_t kDefaultBudgetBytes = size_t(16) << 20;

    ZeroPagedArray() = default;
    // Throws ExternalError (exit 2, naming the size) if the address space cannot be reserved.
    explicit ZeroPagedArray(size_t n, size_t budget_bytes = kDefaultBudgetBytes);
    ~ZeroPagedArray();
    ZeroPagedArray(ZeroPagedArray&& o) noexcept { swap(o); }
    ZeroPagedArray& operator=(ZeroPagedArray&& o) noexcept {
        ZeroPagedArray(std::move(o)).swap(*this);
        return *this;
    }
    ZeroPagedArray(const ZeroPagedArray&) = delete;
    ZeroPagedArray& operator=(const ZeroPagedArray&) = delete;

    size_t size() const { return n_; }
    double* data() { return p_; }
    const double* data() const { return p_; }
    double& operator[](size_t i) { return p_[i]; }
    double operator[](size_t i) const { return p_[i]; }

    // Elements [lo, hi] were written and are zero again. Gives committed pages back once the
    // spans reported since the last give-back cover more than the budget.
    void cleared(size_t lo, size_t hi);
    // Gives back every page reported so far.
    void release();
    // Bytes of the pages reported and not yet given back (an upper bound on what is resident).
    size_t committed_bytes() const;

  private:
    void swap(ZeroPagedArray& o) noexcept;

    double* p_ = nullptr;
    size_t n_ = 0;
    size_t mapped_bytes_ = 0;
    size_t budget_pages_ = 0;
    // Disjoint page spans [first, last] reported since the last give-back, and their total.
    std::vector<std::pair<size_t, size_t>> spans_;
    size_t span_pages_ = 0;
};

}  // namespace photongate::sim
