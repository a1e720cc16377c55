#include "sim/core/zero_pages.h"

#include <fmt/format.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "sim/core/error.h"

namespace photongate::sim {

namespace {

size_t page_bytes() {
    static const size_t bytes = size_t(sysconf(_SC_PAGESIZE));
    return bytes;
}

// More disjoint spans than this and all are given back at once (a scattered pattern).
constexpr size_t kMaxSpans = 32;

}  // namespace

ZeroPagedArray::ZeroPagedArray(size_t n, size_t budget_bytes) : n_(n) {
    if (n == 0) return;
    const size_t page = page_bytes();
    mapped_bytes_ = (n * sizeof(double) + page - 1) / page * page;
    // MAP_NORESERVE: address space only; a page is committed when first written.
    void* p = mmap(nullptr, mapped_bytes_, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED)
        throw ExternalError(
            "system", "mmap",
            fmt::format("cannot reserve {:.3g} GB of address space for {} values (a gate's "
                        "time grid: fewer bins, or a larger ulimit -v): {}",
                        double(mapped_bytes_) / 1e9, n, std::strerror(errno)));
    // No transparent huge pages: a first write would commit 2 MiB, and giving back 4 KiB of it
    // splits the huge page and frees only those pages (hosts with THP "always").
    madvise(p, mapped_bytes_, MADV_NOHUGEPAGE);
    p_ = static_cast<double*>(p);
    budget_pages_ = std::max<size_t>(1, budget_bytes / page);
}

ZeroPagedArray::~ZeroPagedArray() {
    if (p_) munmap(p_, mapped_bytes_);
}

void ZeroPagedArray::swap(ZeroPagedArray& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(n_, o.n_);
    std::swap(mapped_bytes_, o.mapped_bytes_);
    std::swap(budget_pages_, o.budget_pages_);
    std::swap(spans_, o.spans_);
    std::swap(span_pages_, o.span_pages_);
}

void ZeroPagedArray::cleared(size_t lo, size_t hi) {
    if (!p_ || lo > hi || lo >= n_) return;
    hi = std::min(hi, n_ - 1);
    const size_t per_page = page_bytes() / sizeof(double);
    size_t first = lo / per_page, last = hi / per_page;
    // Merge with every span it overlaps or touches.
    for (size_t i = 0; i < spans_.size();) {
        auto [a, b] = spans_[i];
        if (a <= last + 1 && first <= b + 1) {
            first = std::min(first, a), last = std::max(last, b);
            span_pages_ -= b - a + 1;
            spans_[i] = spans_.back();
            spans_.pop_back();
        } else {
            ++i;
        }
    }
    const size_t pages = last - first + 1;
    if (pages > budget_pages_) {
        // A span larger than the budget on its own (an atmosphere over a long gate): the others
        // go, it stays committed for the next pixel, which is likely to reach it again (giving it
        // back would re-fault and re-zero all of it pixel after pixel). Resident: that span.
        release();
        spans_.emplace_back(first, last);
        span_pages_ = pages;
        return;
    }
    spans_.emplace_back(first, last);
    span_pages_ += pages;
    if (span_pages_ > budget_pages_ || spans_.size() > kMaxSpans) release();
}

void ZeroPagedArray::release() {
    const size_t page = page_bytes();
    for (auto [a, b] : spans_) {
        char* base = reinterpret_cast<char*>(p_) + a * page;
        const size_t len = std::min((b - a + 1) * page, mapped_bytes_ - a * page);
        // Private anonymous pages given back read as zero: the invariant holds.
        madvise(base, len, MADV_DONTNEED);
    }
    spans_.clear();
    span_pages_ = 0;
}

size_t ZeroPagedArray::committed_bytes() const {
    return span_pages_ * page_bytes();
}

}  // namespace photongate::sim
