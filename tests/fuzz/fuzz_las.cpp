// libFuzzer: the LAS reader (products/las_reader.h) on arbitrary bytes: the header, the VLRs and
// EVLRs with the CRS, the extra-bytes descriptions, and every point record.
#include "products/las_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace photongate;
    fuzz::quiet();
    const auto& path = fuzz::write_input(data, size, ".las");
    fuzz::expect_refusal_or_success([&] {
        products::LasReader r(path);
        std::vector<uint8_t> extra(r.header().extra_bytes_size);
        products::LasPoint p;
        while (r.read(p, extra)) {
        }
    });
    return 0;
}
