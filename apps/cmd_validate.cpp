#include <fmt/format.h>

#include <iostream>

#include "apps/command.h"
#include "apps/pipeline/pipeline.h"
#include "apps/pipeline/pipeline_inputs.h"
#include "apps/pipeline/study.h"
#include "apps/scene_file.h"
#include "detect/detector.h"
#include "sim/sim_stage.h"

namespace photongate::app {
namespace {

struct ValidateArgs {
    std::string scene;
    bool keys = false;
    std::vector<OptionSpec> options() {
        return {
            {"scene", "scene, detector or pipeline file (JSON with comments)", &scene, true},
            {"--keys", "print every key the file's readers declare, as a Markdown table", &keys,
             false},
        };
    }
};

void print_keys(const std::vector<KeyDoc>& keys) {
    std::cout << "| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|\n";
    for (const KeyDoc& k : keys) {
        if (k.type == "any") continue;
        std::cout << fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", k.path, k.type, k.unit,
                                 k.default_value.empty() ? "required" : "`" + k.default_value + "`",
                                 k.range, k.help);
    }
}

int run_validate(const ValidateArgs& a, const GlobalOptions& g) {
    const ConfigKind kind = config_kind_of(a.scene);
    if (kind == ConfigKind::kStudy) {
        const std::vector<KeyDoc> keys = study_declared_keys(a.scene);
        if (a.keys)
            print_keys(keys);
        else
            std::cout << fmt::format("{}: ok (study)\n", a.scene);
        return 0;
    }
    if (kind == ConfigKind::kDetector) {
        ConfigDocument doc = ConfigDocument::load(a.scene);
        for (const auto& s : g.sets) doc.apply_override(s);
        const detect::DetectorConfig d = detect::read_detector(doc.root());
        doc.finish();
        if (a.keys) {
            print_keys(doc.declared_keys());
        } else {
            std::cout << fmt::format("{}: ok (detector, {} mode)\n", a.scene, detect::mode_name(d));
        }
        return 0;
    }
    if (kind == ConfigKind::kPipeline) {
        const Pipeline p = Pipeline::load(a.scene, g.sets, g.seed);
        if (a.keys) {
            print_keys(p.inputs().pipeline_doc->declared_keys());
        } else {
            std::cout << fmt::format("{}: ok (pipeline, {} pulses; stages {})\n", a.scene,
                                     p.pulses(),
                                     p.has_compare() ? "simulate to compare" : "simulate to dem");
        }
        return 0;
    }
    LoadedScene s = load_scene_file(a.scene, g);
    if (a.keys) {
        print_keys(s.doc.declared_keys());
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
    return command_spec<ValidateArgs>(
        "validate",
        "check a scene, detector or pipeline file (keys, types, ranges; a scene's geometry files "
        "are loaded) and simulate nothing",
        g, run_validate);
}

}  // namespace photongate::app
