// The registry of partial files an interrupt removes (sim/core/interrupt.h); the signal path
// itself is tested on the binary (tests/python/test_interrupt.py).
#include "sim/core/interrupt.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace photongate {
namespace {

TEST(PartialFiles, AreRegisteredWhileTheirGuardLives) {
    const int before = registered_partial_files();
    {
        const PartialFile a("/tmp/a.partial"), b("/tmp/b.partial");
        EXPECT_EQ(registered_partial_files(), before + 2);
        {
            const PartialFile c("/tmp/c.partial");
            EXPECT_EQ(registered_partial_files(), before + 3);
        }
        EXPECT_EQ(registered_partial_files(), before + 2);
    }
    EXPECT_EQ(registered_partial_files(), before);
}

TEST(PartialFiles, AFullTableOrAnOverlongPathIsLeftUnregisteredNotAnError) {
    const int before = registered_partial_files();
    {
        const PartialFile too_long(std::string(5000, 'x'));
        EXPECT_EQ(registered_partial_files(), before);
    }
    std::vector<std::unique_ptr<PartialFile>> many;
    for (int i = 0; i < kMaxPartialFiles + 10; ++i)
        many.push_back(std::make_unique<PartialFile>("/tmp/f" + std::to_string(i) + ".partial"));
    EXPECT_EQ(registered_partial_files(), kMaxPartialFiles);
    many.clear();
    EXPECT_EQ(registered_partial_files(), before);
    // The slots are free again.
    const PartialFile again("/tmp/again.partial");
    EXPECT_EQ(registered_partial_files(), before + 1);
}

}  // namespace
}  // namespace photongate
