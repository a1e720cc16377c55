// The compare stage (DESIGN §7): a DEM warped onto a truth DEM's grid, its error statistics
// overall and by slope class, the USGS quality level met, and the pictures. Writes into a
// directory: report.json (DESIGN §7 names), error_map.tif (DEM − truth on the truth grid, in
// the truth CRS), error_map.png and error_histogram.png (and .svg/.pdf when asked). Every file is
// written as .partial and renamed, report.json last, so a report.json means a complete report.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "products/accuracy.h"
#include "products/figure.h"

namespace photongate::products {

struct CompareOptions {
    std::filesystem::path dem, truth, output_dir;
    std::optional<double> density_pts_m2;  // of the DEM's source cloud, for the quality level
    // Formats of error_map.* and error_histogram.* (PNG always; parse_figure_formats).
    std::vector<FigureFormat> figures{FigureFormat::kPng};
};

struct CompareResult {
    AccuracyReport report;
    std::string report_json;  // as written to report.json
};

CompareResult run_compare(const CompareOptions& opt);

}  // namespace photongate::products
