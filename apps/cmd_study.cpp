// photongate study STUDY.json -o OUTDIR: a parameter sweep, each point a pipeline run in its own
// process, with a shared stage cache, results.csv and the plots (apps/study.h).

#include "apps/command.h"
#include "apps/pipeline/study.h"
#include "products/figure.h"

namespace photongate::app {
namespace {

struct StudyArgs {
    std::string study, output, figures;
    bool force = false;
    std::vector<OptionSpec> options() {
        return {
            {"study", "study file (JSON: pipeline, parameters or runs)", &study, true},
            {"-o,--output", "output directory (runs/, cache/, results.csv, PNG plots)", &output,
             true},
            {"--force", "recompute every stage of every run", &force, false},
            figures_option(&figures),
        };
    }
};

int run_study_command(const StudyArgs& a, const GlobalOptions& g) {
    StudyOptions o{
        a.study, a.output, int(g.threads),
        a.force, g.quiet,  g.overwrite,
        g.sets,  g.seed,   products::parse_figure_formats(a.figures, "command line", "--figures")};
    return run_study(o) == 0 ? 0 : 2;
}

}  // namespace

CommandSpec study_command(GlobalOptions& g) {
    CommandSpec c = command_spec<StudyArgs>(
        "study",
        "sweep config keys: one pipeline run per point, results.csv, RMSEz and run-time plots", g,
        run_study_command);
    c.splits_over_mpi_ranks = true;
    return c;
}

}  // namespace photongate::app
