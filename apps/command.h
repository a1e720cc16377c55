// Commands of the photongate binary. Each command lives in cmd_<name>.cpp and describes itself
// with a CommandSpec: name, one-line summary, options, and the function that runs it. cli.cpp
// turns the specs into the command-line parser (CLI11 is compiled only there) and the help; the
// binary (main.cpp) and the Python module (apps/python) run it.
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "sim/core/journal.h"
#include "sim/sim_config.h"
#include "sim/sim_stage.h"

namespace photongate::app {

// Options every command takes.
struct GlobalOptions {
    std::vector<std::string> sets;  // --set key.path=value
    std::optional<int64_t> seed;
    int64_t threads = 0;
    std::string log_level = "info";
    std::string log_file;
    bool quiet = false;
    bool overwrite = false;
    std::string command_line;  // as typed, for manifests
};

struct OptionSpec {
    std::string flags;  // "-o,--output" or "scene" (positional)
    std::string help;
    std::variant<std::string*, std::vector<std::string>*, int64_t*, double*, bool*,
                 std::optional<int64_t>*>
        target;
    bool required = false;
};

struct CommandSpec {
    std::string name;
    std::string summary;
    std::vector<OptionSpec> options;
    std::function<int()> run;
    // Started by mpirun/srun on several ranks, the command splits its work over them; the
    // others refuse (each rank would redo the whole job and write the same files).
    bool splits_over_mpi_ranks = false;
};

// A command whose flags fill an `Args` struct: `Args::options()` declares each flag beside the
// member it sets, and `run(args, globals)` does the work. The spec owns the Args (the option
// targets point into them, its run holds them), so each command line parses into fresh
// defaults, however many run in one process (the Python module).
template <typename Args>
CommandSpec command_spec(std::string name, std::string summary, const GlobalOptions& g,
                         int (*run)(const Args&, const GlobalOptions&)) {
    const auto a = std::make_shared<Args>();
    CommandSpec c{std::move(name), std::move(summary), a->options(), {}};
    c.run = [a, run, &g] { return run(*a, g); };
    return c;
}

CommandSpec simulate_command(GlobalOptions& g);
CommandSpec validate_command(GlobalOptions& g);
CommandSpec info_command(GlobalOptions& g);
CommandSpec detect_command(GlobalOptions& g);
CommandSpec points_command(GlobalOptions& g);
CommandSpec compare_command(GlobalOptions& g);
CommandSpec dem_command(GlobalOptions& g);
CommandSpec run_command(GlobalOptions& g);
CommandSpec study_command(GlobalOptions& g);
CommandSpec replicate_command(GlobalOptions& g);
CommandSpec survey_command(GlobalOptions& g);

// The simulate stage's cost model (estimator, photons, rays by kind, thread-seconds, the
// indirect pilot), logged under `stage` by photongate simulate and photongate survey.
void log_simulate_cost(const char* stage, const sim::SimConfig& cfg, const sim::SimulateStats& st);

// --figures LIST, for the commands that draw figures (compare, run, study, replicate): formats
// besides PNG, comma-separated (products::parse_figure_formats).
OptionSpec figures_option(std::string* formats);

// --resume and --no-journal, for the commands that keep a resume journal of their finished
// pulses (simulate, detect; sim/core/journal.h). mode() gives what to do with OUTPUT.resume:
// both flags together are a usage error, and so is a journal already there without --resume
// (it holds an interrupted run's work) unless --overwrite, which starts over (and with
// --no-journal removes it).
struct ResumeFlags {
    bool resume = false, no_journal = false;
    ResumeMode mode(const std::string& output, bool overwrite) const;
};
std::vector<OptionSpec> resume_options(ResumeFlags* flags, const char* output);

// Shared by commands: refuses to replace an existing output unless --overwrite was given, and
// an output that is one of `inputs` always.
void check_output_path(const std::string& path, bool overwrite,
                       std::initializer_list<std::string> inputs = {});
// The output is none of `inputs` (check_output_path's test, for the files a config names: a
// scene's DEM, meshes, trajectory, its ConfigDocument::paths_read()).
void check_output_not_an_input(const std::string& path,
                               const std::vector<std::filesystem::path>& inputs);
// Peak resident memory of this process, bytes.
uint64_t peak_memory_bytes();

}  // namespace photongate::app
