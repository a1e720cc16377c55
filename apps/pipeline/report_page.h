// Report pages: one self-contained HTML file per compare, run, study and replicate directory
// (report.html), readable offline in any browser: CSS inline, the PNG figures embedded as data:
// URIs, no script, nothing fetched. A page is built from the files the directory already holds
// (report.json, manifest.json, study.json, replicate_report.json and the figures), so it can be
// rebuilt from them and says nothing they do not.
//
// Every number or word on a page that comes from a JSON file is marked
//   <span data-json="FILE#POINTER" data-decimals="D">0.1517</span>
// (FILE relative to the page, POINTER an RFC 6901 JSON pointer; data-null when the value is
// null or absent, shown as "n/a"), so a test opens the page in a real browser and checks every
// shown figure against its source (tests/report/check_report_page.py). docs/report.md shows a
// page.
#pragma once

#include <filesystem>

namespace photongate::app {

// DIR/report.html for `photongate compare` output (report.json, error_map.png,
// error_histogram.png): the summary, the error pictures and the slope classes.
void write_compare_page(const std::filesystem::path& dir);

// RUN/report.html for `photongate run` output (manifest.json, report/): the summary, the error
// budget beside the measured figures, the pictures, slope classes, stage times and cache use,
// calibration and navigation, the inputs. A run without a compare stage gets the rest.
void write_run_page(const std::filesystem::path& run_dir);

// OUT/report.html for `photongate study` output (study.json, each run's manifest.json and
// report/report.json, the plots): the swept parameters, the results table and the plots.
void write_study_page(const std::filesystem::path& study_dir);

// OUT/report.html for `photongate replicate` output (replicate_report.json, its plots, sim/):
// the real file and inferred survey, real against simulated density, returns, cloud-to-cloud
// distances and the DTM difference.
void write_replicate_page(const std::filesystem::path& dir);

}  // namespace photongate::app
