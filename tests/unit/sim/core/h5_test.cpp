// The chunk compressor of the cube writer (sim/core/h5.h compress_chunk): one zlib stream with
// a level per shuffled byte plane must inflate, with zlib's own decoder (what HDF5's deflate
// filter calls), to the shuffled bytes of the input, whatever mix of stored and compressed
// planes the entropy test picks.
#include "sim/core/h5.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <vector>

#include "sim/core/error.h"

namespace photongate::h5 {
namespace {

// The H5Z shuffle of `bytes` (value size `size`): byte j of every value together.
std::vector<uint8_t> shuffled(const std::vector<uint8_t>& bytes, size_t size) {
    const size_t n = bytes.size() / size;
    std::vector<uint8_t> out(bytes.size());
    for (size_t j = 0; j < size; ++j)
        for (size_t i = 0; i < n; ++i) out[j * n + i] = bytes[i * size + j];
    std::memcpy(out.data() + n * size, bytes.data() + n * size, bytes.size() - n * size);
    return out;
}

std::vector<uint8_t> inflated(const std::vector<uint8_t>& z, size_t bytes) {
    std::vector<uint8_t> out(bytes);
    uLongf size = uLongf(bytes);
    EXPECT_EQ(uncompress(out.data(), &size, z.data(), uLong(z.size())), Z_OK);
    EXPECT_EQ(size, bytes);
    return out;
}

TEST(CompressChunk, MixedPlanesInflateToTheShuffledInput) {
    std::mt19937 gen(4);
    // Noisy float counts (random low mantissa: stored planes), smooth integers (all planes
    // compressed), all zeros, random bytes (every plane stored), and an odd tail.
    std::normal_distribution<float> noise(50.0f, 7.0f);
    std::vector<float> counts(65536);
    for (float& v : counts) v = noise(gen);
    std::vector<uint32_t> ramp(16384);
    for (size_t i = 0; i < ramp.size(); ++i) ramp[i] = uint32_t(i / 3);
    std::vector<uint8_t> randoms(40001);
    for (auto& b : randoms) b = uint8_t(gen());
    struct Case {
        std::vector<uint8_t> bytes;
        size_t value_size;
    };
    auto bytes_of = [](const void* p, size_t n) {
        return std::vector<uint8_t>((const uint8_t*)p, (const uint8_t*)p + n);
    };
    std::vector<Case> cases = {{bytes_of(counts.data(), counts.size() * 4), 4},
                               {bytes_of(ramp.data(), ramp.size() * 4), 4},
                               {std::vector<uint8_t>(8192, 0), 8},
                               {randoms, 4},
                               {randoms, 1}};
    for (const Case& c : cases) {
        const std::vector<uint8_t> z = compress_chunk(c.bytes.data(), c.bytes.size(), c.value_size);
        EXPECT_EQ(inflated(z, c.bytes.size()),
                  c.value_size > 1 ? shuffled(c.bytes, c.value_size) : c.bytes)
            << c.bytes.size() << " bytes of " << c.value_size;
    }
    // The noisy counts: the two low planes are stored, so the stream is at least half the input;
    // the exponent plane still compresses, so it is well under the whole.
    const std::vector<uint8_t> z = compress_chunk(counts.data(), counts.size() * 4, 4);
    EXPECT_GT(z.size(), counts.size() * 2);
    EXPECT_LT(z.size(), counts.size() * 4 * 9 / 10);
}

// Number attributes round-trip, and one read as a single number must hold one value: an array
// read as a scalar named its problem instead of writing past the scalar.
TEST(Attributes, NumbersRoundTripAndAnArrayIsNotAScalar) {
    const std::filesystem::path path =
        std::filesystem::temp_directory_path() / "photongate_h5_attr_test.h5";
    {
        File f = File::create(path);
        f.write_attr("n", int64_t(-7));
        f.write_attr("x", 2.5);
        f.write_attr("v", std::vector<double>{1.0, 2.0, 3.0});
        f.write_attr("empty", std::vector<double>{});
    }
    const File f = File::open(path);
    EXPECT_EQ(f.attr_int("n"), -7);
    EXPECT_EQ(f.attr_double("x"), 2.5);
    EXPECT_EQ(f.attr_doubles("v"), (std::vector<double>{1.0, 2.0, 3.0}));
    EXPECT_TRUE(f.attr_doubles("empty").empty());
    EXPECT_EQ(f.attr_doubles("x"), std::vector<double>{2.5});
    try {
        (void)f.attr_int("v");
        ADD_FAILURE() << "an array read as one integer";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("'v' holds 3 values, expected an integer alone"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_THROW((void)f.attr_double("missing"), InputError);
    std::filesystem::remove(path);
}

}  // namespace
}  // namespace photongate::h5
