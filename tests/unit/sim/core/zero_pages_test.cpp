#include "sim/core/zero_pages.h"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace photongate::sim {
namespace {

const size_t kPage = size_t(sysconf(_SC_PAGESIZE));
const size_t kPerPage = kPage / sizeof(double);

// Pages of the array the kernel holds in memory (mincore), the ground truth for "costs memory".
size_t resident_pages(const ZeroPagedArray& a) {
    const size_t pages = (a.size() * sizeof(double) + kPage - 1) / kPage;
    std::vector<unsigned char> in_core(pages);
    EXPECT_EQ(mincore(const_cast<double*>(a.data()), pages * kPage, in_core.data()), 0);
    size_t n = 0;
    for (unsigned char c : in_core) n += c & 1;
    return n;
}

void write_and_clear(ZeroPagedArray& a, size_t lo, size_t hi) {
    for (size_t i = lo; i <= hi; ++i) a[i] = double(i) + 1.0;
    for (size_t i = lo; i <= hi; ++i) a[i] = 0.0;
    a.cleared(lo, hi);
}

TEST(ZeroPagedArray, ReadsAsZeroAndCostsNothingUntilWritten) {
    // 10⁸ doubles, 800 MB of address space: nothing resident until a write, then one page.
    ZeroPagedArray a(size_t(1e8));
    ASSERT_EQ(a.size(), size_t(1e8));
    EXPECT_EQ(resident_pages(a), size_t(0));
    a[12345678] = 2.5;
    EXPECT_EQ(resident_pages(a), size_t(1));
    EXPECT_EQ(a[12345678], 2.5);
    // Everything else reads as zero (reads map the kernel's shared zero page; mincore counts
    // those as present, so residency is not checked after them).
    for (size_t i = 0; i < a.size(); i += kPerPage * 97) {
        if (i != 12345678) {
            ASSERT_EQ(a[i], 0.0) << i;
        }
    }
}

TEST(ZeroPagedArray, SpansWithinTheBudgetStayCommitted) {
    ZeroPagedArray a(size_t(1e7), 64 * kPage);
    write_and_clear(a, 1000, 1000 + 8 * kPerPage - 1);  // 8 pages (9 if unaligned)
    const size_t committed = a.committed_bytes();
    EXPECT_GE(committed, 8 * kPage);
    EXPECT_LE(committed, 9 * kPage);
    EXPECT_EQ(resident_pages(a), committed / kPage);
    // The same span again: merged, not counted twice.
    write_and_clear(a, 1000, 1000 + 8 * kPerPage - 1);
    EXPECT_EQ(a.committed_bytes(), committed);
}

TEST(ZeroPagedArray, PagesPastTheBudgetAreGivenBackAndReadAsZero) {
    // Spans scattered over a 10⁷-element array (80 MB), each of 5 pages, budget 64 pages: the
    // resident part never exceeds the budget plus one span, and what was given back reads zero.
    ZeroPagedArray a(size_t(1e7), 64 * kPage);
    size_t peak = 0;
    for (size_t s = 0; s < 400; ++s) {
        const size_t lo = (s * 2654435761u) % (a.size() - 5 * kPerPage);
        write_and_clear(a, lo, lo + 5 * kPerPage - 1);
        peak = std::max(peak, resident_pages(a));
        ASSERT_LE(a.committed_bytes(), 64 * kPage);
    }
    EXPECT_LE(peak, size_t(64 + 6));
    a.release();
    EXPECT_EQ(resident_pages(a), size_t(0));
    EXPECT_EQ(a.committed_bytes(), size_t(0));
    for (size_t i = 0; i < a.size(); i += 997) ASSERT_EQ(a[i], 0.0) << i;
}

TEST(ZeroPagedArray, ASpanLargerThanTheBudgetStaysAloneAndTheOthersGo) {
    ZeroPagedArray a(size_t(1e6), 16 * kPage);
    write_and_clear(a, 0, 4 * kPerPage - 1);   // 4 pages, within the budget
    write_and_clear(a, 500000, a.size() - 1);  // ~976 pages, over it on its own
    const size_t big = (a.size() - 1) / kPerPage - 500000 / kPerPage + 1;
    EXPECT_EQ(a.committed_bytes(), big * kPage);
    EXPECT_EQ(resident_pages(a), big);  // the small span's 4 pages were given back
    // The next pixel reaching the same span finds it committed: nothing more is resident.
    write_and_clear(a, 500000, a.size() - 1);
    EXPECT_EQ(resident_pages(a), big);
    a.release();
    EXPECT_EQ(resident_pages(a), size_t(0));
}

TEST(ZeroPagedArray, MovesOwnership) {
    ZeroPagedArray a(1000);
    a[3] = 1.0;
    ZeroPagedArray b(std::move(a));
    EXPECT_EQ(b[3], 1.0);
    EXPECT_EQ(b.size(), size_t(1000));
    EXPECT_EQ(a.size(), size_t(0));
    a = std::move(b);
    EXPECT_EQ(a[3], 1.0);
    ZeroPagedArray empty;
    EXPECT_EQ(empty.size(), size_t(0));
    empty.cleared(0, 10);  // nothing to do, no crash
}

}  // namespace
}  // namespace photongate::sim
