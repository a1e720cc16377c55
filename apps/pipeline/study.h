// `photongate study STUDY.json -o OUTDIR`: a sweep over config keys, each point a pipeline run.
//
// The study file:
//   {"pipeline": "pipeline.json",              // a file (paths in it relative to itself)
//    "parameters": {"scene.instrument.gate.delta_ns": [0.25, 0.5, 1.0],
//                   "scene.platform.flight_lines.0.start_enu_m.2": [300, 500]},
//    "mode": "product",                        // "product" (cartesian) or "zip" (i-th values
//    together) "runs": [{"detector": "geiger.json"}, ...],   // instead of "parameters": an
//    explicit list "parallel_runs": 0, "threads_per_run": 0}     // 0 = from the core count
// Keys are --set paths of `photongate run` (scene.*, detector.*, points.*, dem.*, compare.*, seed);
// the product varies the alphabetically last key fastest (config objects keep keys sorted).
//
// Each point is `photongate run` in a child process (OUTDIR/runs/NNN/, its log in log.txt) with
// a stage cache shared by all of them (OUTDIR/cache/): the unit of work is a pure function of
// the pipeline file, its overrides and the seed, so runs can be spread over processes (and, in
// the scale work, MPI ranks) without changing a result. Every point is loaded and checked before
// any runs. Points that share a stage key (a sweep over a detector key shares the simulation)
// are not started while another run is computing that stage, so each stage is computed once.
// Results: OUTDIR/results.csv (one row per run), OUTDIR/rmse_vs_<param>.png for each swept
// parameter, OUTDIR/time_vs_rmse.png (every run and the Pareto front of cost against error),
// OUTDIR/study.json (the expanded points and where their runs are).
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "products/figure.h"
#include "sim/core/config.h"

namespace photongate::app {

struct StudyOptions {
    std::filesystem::path study_file, output_dir;
    int threads = 0;     // cores to use in all (0 = all)
    bool force = false;  // recompute every stage of every run
    bool quiet = false;
    bool overwrite = false;
    std::vector<std::string> sets;  // --set for every point (the point's own come after)
    std::optional<int64_t> seed;    // --seed for every point
    // Formats of the study's plots (PNG always). The runs' own figures follow their pipeline's
    // compare.figures.
    std::vector<products::FigureFormat> figures{products::FigureFormat::kPng};
};

// Returns the number of failed runs (0 = all succeeded).
int run_study(const StudyOptions& opt);
// Reads a study file as run_study does (every check) and returns the keys it declared
// (`photongate validate --keys`, docs/study-keys.md).
std::vector<KeyDoc> study_declared_keys(const std::filesystem::path& file);

// Pareto front (minimise both): indices of the points not dominated by another, sorted by x
// (then by index). A point dominates another if it is ≤ in both coordinates and < in one; of
// exact duplicates on the front all are kept. Points with a NaN coordinate are ignored.
std::vector<size_t> pareto_front(std::span<const double> x, std::span<const double> y);

}  // namespace photongate::app
