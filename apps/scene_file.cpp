#include "apps/scene_file.h"

namespace photongate::app {

LoadedScene load_scene_file(const std::string& path, const GlobalOptions& g,
                            const std::vector<std::string>& extra_sets) {
    ConfigDocument doc = ConfigDocument::load(path);
    for (const auto& s : extra_sets) doc.apply_override(s);
    if (g.seed) doc.apply_override("simulation.seed=" + std::to_string(*g.seed));
    for (const auto& s : g.sets) doc.apply_override(s);
    sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    return {std::move(doc), std::move(cfg)};
}

}  // namespace photongate::app
