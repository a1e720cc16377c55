// libFuzzer: the scene config (JSON text → ConfigDocument → SimConfig, with every check the
// simulate command makes before it builds the scene) and the detector config.
#include "detect/detector.h"
#include "sim/core/config.h"
#include "sim/sim_config.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace photongate;
    fuzz::quiet();
    const std::string text(reinterpret_cast<const char*>(data), size);
    fuzz::expect_refusal_or_success([&] {
        ConfigDocument doc = ConfigDocument::from_text(text, "fuzz.json", "/nonexistent");
        (void)sim::read_sim_config(doc.root());
    });
    fuzz::expect_refusal_or_success([&] {
        ConfigDocument doc = ConfigDocument::from_text(text, "fuzz.json", "/nonexistent");
        (void)detect::read_detector(doc.root());
    });
    return 0;
}
