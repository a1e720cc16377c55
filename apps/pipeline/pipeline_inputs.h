// What Pipeline::load() reads: the documents (kept for the resolved config), the configs of every
// stage, the fingerprinted input files and the stage keys. Private to apps/pipeline*.cpp.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "detect/detector.h"
#include "products/dem.h"
#include "products/figure.h"
#include "products/points_stage.h"
#include "sim/core/config.h"
#include "sim/sim_config.h"

namespace photongate::app {

struct InputFile {
    std::string role;  // "scene", "detector", "scene:<path>", "truth"
    std::filesystem::path path;
    std::string sha256;
};

struct PipelineInputs {
    std::filesystem::path file;
    std::unique_ptr<ConfigDocument> pipeline_doc, scene_doc, detector_doc;
    sim::SimConfig sim;
    detect::DetectorConfig detector;
    products::PointsOptions points;  // paths filled in by the run
    products::DemOptions dem;
    bool dsm = false;
    std::optional<std::filesystem::path> truth;
    std::optional<double> density_pts_m2;
    std::vector<products::FigureFormat> figures{products::FigureFormat::kPng};  // compare.figures
    std::vector<InputFile> files;
    std::array<std::string, 5> keys;
    nlohmann::ordered_json resolved;
};

}  // namespace photongate::app
