// `photongate replicate REAL.las -o OUTDIR`: simulate a survey comparable to a real one and
// compare the two clouds (DESIGN §7, "Real LAS comparison"; docs/replicate.md).
//
//  1. The real cloud in a metric working CRS: the file's own when it is projected in metres,
//     else the WGS 84 UTM zone of its centre (feet → metres, heights × the vertical unit):
//     OUTDIR/real.las.
//  2. Truth surfaces from it with the DEM stage's code: real_dtm.tif (ground, TIN) and
//     real_dsm.tif (first returns, TIN, small gaps filled).
//  3. A scene: the DTM as terrain, and a voxel canopy of leaf area density estimated from the
//     returns over cells whose DSM stands more than 2 m above the DTM (MacArthur–Horn per
//     column; real_canopy_lad_I_J.tif, tiles of 1 km), flat-topped opaque columns (roofs) as a DSM
//     height field (real_canopy.tif); origin at the tile centre. Heights are taken as they are
//     (orthometric heights stand in for ellipsoidal ones: truth and simulation share the
//     convention).
//  4. The flight geometry over the tile (the real DSM's valid cells): flight lines are the point
//     source ids holding >= 5 % of the points; heading and speed from GPS time. When the file has
//     scan angles, each line's nadir track and altitude are fitted to across-track position
//     against tan(scan angle), and the triangle scanner's amplitude is the widest angle at which
//     a line sees the tile; else strips tile the extent across the heading (swath = strip, 15 deg
//     or the 99th percentile of |scan angle|). A pilot run at a fraction of a first-guess pulse
//     rate measures the first-return density reached over the tile; the survey's rate is
//     rescaled by target / reached. Single-pixel linear-mode waveform receiver (4 returns); a
//     radius noise filter removes false alarms.
//  5. photongate run of that pipeline into OUTDIR/sim/ (the pilot into OUTDIR/pilot/).
//  6. The comparison over the tile, OUTDIR/replicate_report.json: densities, return numbers,
//     per class (2, 6, 3-5, other) and per cover (open, low, tall), multiple returns split by
//     tall (canopy) cells, cloud-to-cloud distances, the simulated DTM against the real one on
//     the whole tile and on open ground, and, with --truth-dtm, the real DTM against a supplied
//     one; plots return_numbers.png and c2c_distance_cdf.png.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "products/figure.h"

namespace photongate::app {

struct ReplicateOptions {
    std::filesystem::path las, output_dir;
    std::string assume_crs;  // CRS for a LAS (and --truth-dtm) that has none
    std::optional<std::filesystem::path> truth_dtm;
    std::optional<std::filesystem::path> detector;  // default: built-in linear waveform receiver
    double resolution_m = 1.0;
    double density_scale = 1.0;  // simulated density = real × this
    int64_t photons_per_pulse = 400;
    int64_t max_pulses = 400000;
    uint64_t seed = 1;
    int threads = 0;
    bool progress = true;
    bool force = false;
    std::vector<products::FigureFormat> figures{products::FigureFormat::kPng};  // of the plots
};

// Returns the report (JSON text), also written to OUTDIR/replicate_report.json.
std::string run_replicate(const ReplicateOptions& opt);

}  // namespace photongate::app
