#include <fmt/format.h>

#include "apps/command.h"
#include "apps/pipeline/pipeline.h"
#include "apps/pipeline/survey.h"
#include "apps/scene_file.h"
#include "products/las_io.h"
#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"

namespace photongate::app {
namespace {

struct SurveyArgs {
    std::string scene, detector, points, output;
    std::optional<int64_t> photons;
    std::vector<OptionSpec> options() {
        return {
            {"scene", "scene file (JSON with comments)", &scene, true},
            {"--detector", "detector file (JSON)", &detector, true},
            {"--points", "points options (JSON: the pipeline file's \"points\" section)", &points,
             false},
            {"-o,--output", "LAS file to write (with its .json sidecar)", &output, true},
            {"--photons", "photons traced per pulse (overrides simulation.photons_per_pulse)",
             &photons, false},
        };
    }
};

// --set KEY=V goes to the scene; detector.KEY=V and points.KEY=V to those documents.
void split_sets(const std::vector<std::string>& sets, std::vector<std::string>& scene,
                std::vector<std::string>& detector, std::vector<std::string>& points) {
    for (const std::string& s : sets) {
        if (s.rfind("detector.", 0) == 0) {
            detector.push_back(s.substr(9));
        } else if (s.rfind("points.", 0) == 0) {
            points.push_back(s.substr(7));
        } else {
            scene.push_back(s.rfind("scene.", 0) == 0 ? s.substr(6) : s);
        }
    }
}

int run_survey_command(const SurveyArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.scene, a.detector, a.points});
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::check_las_output_name(a.output);
    std::vector<std::string> scene_sets, det_sets, points_sets;
    split_sets(g.sets, scene_sets, det_sets, points_sets);
    if (a.photons) {
        if (*a.photons < 1)
            throw UsageError(fmt::format("--photons {}: must be at least 1", *a.photons));
        scene_sets.insert(scene_sets.begin(),
                          "simulation.photons_per_pulse=" + std::to_string(*a.photons));
    }
    GlobalOptions scene_g = g;
    scene_g.sets.clear();
    LoadedScene s = load_scene_file(a.scene, scene_g, scene_sets);
    check_output_not_an_input(a.output, s.doc.paths_read());

    ConfigDocument det_doc = ConfigDocument::load(a.detector);
    if (g.seed) det_doc.apply_override("seed=" + std::to_string(*g.seed));
    for (const auto& x : det_sets) det_doc.apply_override(x);
    const detect::DetectorConfig det_cfg = detect::read_detector(det_doc.root());
    det_doc.finish();

    products::PointsOptions po;
    if (!a.points.empty()) {
        ConfigDocument pdoc = ConfigDocument::load(a.points);
        for (const auto& x : points_sets) pdoc.apply_override(x);
        po = read_points_section(pdoc.root());
        pdoc.finish();
    } else if (!points_sets.empty()) {
        ConfigDocument pdoc = ConfigDocument::from_text("{}", "--set points.*", ".");
        for (const auto& x : points_sets) pdoc.apply_override(x);
        po = read_points_section(pdoc.root());
        pdoc.finish();
    }
    po.output = a.output;

    Progress progress("survey", "pulses", s.config.total_pulses(), !g.quiet);
    const SurveyStats st =
        run_survey(s.config, s.doc.dump(), det_cfg, det_doc.dump(), po, int(g.threads), progress);
    progress.finish();
    const sim::SimulateStats& ss = st.simulate;
    log_simulate_cost("survey", s.config, ss);
    const double per_pulse = 1e6 / std::max<uint64_t>(1, ss.pulses);
    log::info("survey", "{} pulses, {} detections, {} points -> {} (no cube, no detections file)",
              ss.pulses, st.detections, st.points.points, a.output);
    log::info(
        "survey",
        "wall {:.2f} s: simulate + detect {:.2f} s ({:.2f} us/pulse), points {:.2f} s "
        "({:.2f} us/pulse: georeference {:.2f} s with {} CRS patches, {} points exact; filters "
        "{:.2f} s, LAS {:.2f} s); "
        "thread-seconds: capture {:.2f}, shoot {:.2f}, detect {:.2f}; peak memory {:.0f} MiB",
        st.wall_s, st.simulate_detect_wall_s, st.simulate_detect_wall_s * per_pulse,
        st.points.wall_s, st.points.wall_s * per_pulse, st.points.georeference_s,
        st.points.crs_patches, st.points.crs_exact_points, st.points.filters_s, st.points.write_s,
        ss.capture.gather_s, ss.shoot_s, st.detect_thread_s, peak_memory_bytes() / 1048576.0);
    return 0;
}

}  // namespace

CommandSpec survey_command(GlobalOptions& g) {
    return command_spec<SurveyArgs>("survey",
                                    "simulate, detect and georeference in one pass straight to a "
                                    "LAS file (no cube, no detections file)",
                                    g, run_survey_command);
}

}  // namespace photongate::app
