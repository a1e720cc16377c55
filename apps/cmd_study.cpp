// photongate study STUDY.json -o OUTDIR: a parameter sweep, each point a pipeline run in its own
// process, with a shared stage cache, results.csv and the plots (apps/study.h).
#include <memory>

#include "apps/command.h"
#include "apps/pipeline/study.h"
#include "products/figure.h"

namespace photongate::app {
namespace {

struct StudyArgs {
    std::string study, output, figures;
    bool force = false;
};

}  // namespace

CommandSpec study_command(GlobalOptions& g) {
    // Owned by the spec (its option targets point into it, its run holds it): each command line
    // parses into fresh defaults, however many run in one process (the Python module).
    const auto a = std::make_shared<StudyArgs>();
    CommandSpec c;
    c.name = "study";
    c.summary =
        "sweep config keys: one pipeline run per point, results.csv, RMSEz and run-time plots";
    c.options = {
        {"study", "study file (JSON: pipeline, parameters or runs)", &a->study, true},
        {"-o,--output", "output directory (runs/, cache/, results.csv, PNG plots)", &a->output,
         true},
        {"--force", "recompute every stage of every run", &a->force, false},
        figures_option(&a->figures),
    };
    c.splits_over_mpi_ranks = true;
    c.run = [a, &g] {
        StudyOptions o{a->study,
                       a->output,
                       int(g.threads),
                       a->force,
                       g.quiet,
                       g.overwrite,
                       g.sets,
                       g.seed,
                       products::parse_figure_formats(a->figures, "command line", "--figures")};
        return run_study(o) == 0 ? 0 : 2;
    };
    return c;
}

}  // namespace photongate::app
