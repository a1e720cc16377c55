#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "apps/command.h"
#include "apps/scene_file.h"
#include "sim/sim_stage.h"

namespace photongate::app {
namespace {

struct ValidateArgs {
    std::string scene;
    bool keys = false;
};

int run_validate(const ValidateArgs& a, const GlobalOptions& g) {
    LoadedScene s = load_scene_file(a.scene, g);
    if (a.keys) {
        std::cout
            << "| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|\n";
        for (const KeyDoc& k : s.doc.declared_keys()) {
            if (k.type == "any") continue;
            std::cout << fmt::format(
                "| `{}` | {} | {} | {} | {} | {} |\n", k.path, k.type, k.unit,
                k.default_value.empty() ? "required" : "`" + k.default_value + "`", k.range,
                k.help);
        }
        return 0;
    }
    const auto& c = s.config;
    // Load the geometry as simulate would (the DEMs' view windows, OBJ files, the BVH): a file
    // that is not what its key says (a text file named as a DEM) fails here, not after set-up.
    const sim::Simulator simulator(c);
    std::cout << fmt::format(
        "{}: ok ({} geometries, {} triangles, {} materials, {} tasks, {} pulses, {}x{} pixels, {} "
        "bins)\n",
        a.scene, c.scene.geometry.size(), simulator.triangle_count(), c.scene.materials.size(),
        c.tasks.size(), c.total_pulses(), c.instrument.receiver.focal_plane.rows,
        c.instrument.receiver.focal_plane.cols, c.instrument.gate.n_bins);
    return 0;
}

}  // namespace

CommandSpec validate_command(GlobalOptions& g) {
    // Owned by the spec (its option targets point into it, its run holds it): each command line
    // parses into fresh defaults, however many run in one process (the Python module).
    const auto a = std::make_shared<ValidateArgs>();
    CommandSpec c;
    c.name = "validate";
    c.summary =
        "check a scene file (keys, types, ranges; loads its geometry files) and simulate nothing";
    c.options = {
        {"scene", "scene file (JSON with comments)", &a->scene, true},
        {"--keys", "print every key the file's readers declare, as a Markdown table", &a->keys,
         false},
    };
    c.run = [a, &g] { return run_validate(*a, g); };
    return c;
}

}  // namespace photongate::app
