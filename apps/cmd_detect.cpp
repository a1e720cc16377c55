#include <fmt/format.h>

#include "apps/command.h"
#include "detect/detect_stage.h"
#include "sim/core/config.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "sim/sim_records.h"

namespace photongate::app {
namespace {

struct DetectArgs {
    std::string cube, detector, output;
    ResumeFlags journal;
    std::vector<OptionSpec> options() {
        std::vector<OptionSpec> o = {
            {"cube", "cube file from photongate simulate", &cube, true},
            {"--detector", "detector file (JSON: \"mode\": \"geiger\" or \"linear\")", &detector,
             true},
            {"-o,--output", "detections file to write (HDF5)", &output, true},
        };
        for (OptionSpec& r : resume_options(&journal, "OUTPUT")) o.push_back(r);
        return o;
    }
};

int run_detect_command(const DetectArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.cube, a.detector});
    const ResumeMode resume = a.journal.mode(a.output, g.overwrite);
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    ConfigDocument doc = ConfigDocument::load(a.detector);
    if (g.seed) doc.apply_override("seed=" + std::to_string(*g.seed));
    for (const auto& s : g.sets) doc.apply_override(s);
    const detect::DetectorConfig cfg = detect::read_detector(doc.root());
    doc.finish();
    const uint64_t n_pulses =
        sim::CubeReader(a.cube, sim::PulseTable::kStreamed).pulse_count();  // checks the cube first
    Progress progress("detect", "pulses", n_pulses, !g.quiet);
    detect::DetectOptions opt{a.cube, a.output, int(g.threads)};
    opt.journal = !a.journal.no_journal;
    opt.resume = resume;
    const detect::DetectStats st = detect::run_detect(cfg, doc.dump(), opt, progress);
    progress.finish();
    std::string labels;
    for (int i = 0; i < detect::kLabelCount; ++i)
        if (st.by_label[i])
            labels += fmt::format("{}{} {}", labels.empty() ? "" : ", ", st.by_label[i],
                                  detect::label_name(detect::Label(i)));
    log::info("detect", "{} mode: {} pulses, {} detections ({}) -> {}", detect::mode_name(cfg),
              st.pulses, st.detections, labels.empty() ? "none" : labels, a.output);
    if (st.resumed > 0)
        log::info("detect", "of the {} pulses, {} from the resume journal", st.pulses, st.resumed);
    if (st.pixel_pulses_with_signal)
        log::info("detect", "detection probability {:.4f} ({} of {} pixel-pulses with signal)",
                  double(st.pixel_pulses_with_signal_detected) / st.pixel_pulses_with_signal,
                  st.pixel_pulses_with_signal_detected, st.pixel_pulses_with_signal);
    log::info("detect",
              "wall {:.2f} s; {:.3g} pulses/s, {:.3g} pixel-pulses/s; peak memory {:.0f} MiB",
              st.wall_s, st.pulses / std::max(1e-9, st.wall_s),
              st.pixels / std::max(1e-9, st.wall_s), peak_memory_bytes() / 1048576.0);
    return 0;
}

}  // namespace

CommandSpec detect_command(GlobalOptions& g) {
    return command_spec<DetectArgs>(
        "detect",
        "turn a cube's expected counts into detections (Geiger-mode or linear-mode focal plane)", g,
        run_detect_command);
}

}  // namespace photongate::app
