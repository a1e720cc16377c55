// Loading a scene file for a command: parse, apply --set and --seed, read every key.
#pragma once

#include <string>

#include "apps/command.h"
#include "sim/core/config.h"
#include "sim/sim_config.h"

namespace photongate::app {

struct LoadedScene {
    ConfigDocument doc;
    sim::SimConfig config;
};

// extra_sets are applied before the user's --set (e.g. --photons).
LoadedScene load_scene_file(const std::string& path, const GlobalOptions& g,
                            const std::vector<std::string>& extra_sets = {});

}  // namespace photongate::app
