// libFuzzer: the OBJ loader (sim/scene/obj_loader.h), with the material lookup a scene uses.
#include "sim/scene/obj_loader.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace photongate;
    fuzz::quiet();
    const auto& path = fuzz::write_input(data, size, ".obj");
    fuzz::expect_refusal_or_success([&] {
        size_t dropped = 0;
        (void)sim::load_obj(
            path, glm::dvec3(10, -20, 5), 1.0,
            [](const std::string& name) -> uint16_t {
                if (name.size() > 64) throw ConfigError("fuzz.json: no such material");
                return uint16_t(name.size());
            },
            &dropped);
    });
    return 0;
}
