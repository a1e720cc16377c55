// The command line: the command specs (cmd_*.cpp) turned into a CLI11 parser, run in process.
#include "apps/cli.h"

#include <fmt/format.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "apps/command.h"
#include "apps/pipeline/mpi_world.h"
#include "products/laz_io.h"
#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/core/version.h"

namespace photongate::app {

uint64_t peak_memory_bytes() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return uint64_t(ru.ru_maxrss) * 1024;
}

OptionSpec figures_option(std::string* formats) {
    return {"--figures",
            "figure formats besides PNG, comma-separated: svg, pdf (vector figures for papers)",
            formats, false};
}

ResumeMode ResumeFlags::mode(const std::string& output, bool overwrite) const {
    if (resume && no_journal)
        throw UsageError("--resume and --no-journal: a run without a journal cannot resume");
    const std::string journal = output + ".resume";
    std::error_code ec;
    if (!resume && std::filesystem::exists(journal, ec)) {
        if (!overwrite)
            throw UsageError(journal +
                             " holds the finished pulses of an interrupted run: --resume "
                             "continues it, --overwrite starts over");
        if (no_journal) std::filesystem::remove(journal, ec);
    }
    return resume ? ResumeMode::kContinue : ResumeMode::kStartOver;
}

std::vector<OptionSpec> resume_options(ResumeFlags* flags, const char* output) {
    return {{"--resume",
             fmt::format("continue an interrupted run from {}.resume, the journal of its finished "
                         "pulses (same inputs and program: the output is the one an "
                         "uninterrupted run writes)",
                         output),
             &flags->resume, false},
            {"--no-journal",
             fmt::format("do not keep {}.resume while running (saves its disk space, about the "
                         "output's data uncompressed; an interrupted run then starts over)",
                         output),
             &flags->no_journal, false}};
}

void check_output_not_an_input(const std::string& path,
                               const std::vector<std::filesystem::path>& inputs) {
    // An output that is one of the inputs would replace what is being read (--overwrite or not).
    for (const auto& in : inputs) {
        std::error_code ec;
        const bool same = std::filesystem::exists(path, ec) && std::filesystem::exists(in, ec)
                              ? std::filesystem::equivalent(path, in, ec)
                              : std::filesystem::weakly_canonical(path, ec) ==
                                    std::filesystem::weakly_canonical(in, ec);
        if (same)
            throw UsageError(fmt::format("{}: the output is also an input ({}); write it elsewhere",
                                         path, in.string()));
    }
}

void check_output_path(const std::string& path, bool overwrite,
                       std::initializer_list<std::string> inputs) {
    check_output_not_an_input(path, {inputs.begin(), inputs.end()});
    std::error_code ec;
    if (std::filesystem::exists(path, ec) && !overwrite)
        throw UsageError(path + " exists; pass --overwrite to replace it");
}

namespace {

void add_option(CLI::App& cmd, const OptionSpec& o) {
    std::visit(
        [&](auto* target) {
            using T = std::remove_pointer_t<decltype(target)>;
            CLI::Option* opt;
            if constexpr (std::is_same_v<T, bool>) {
                opt = cmd.add_flag(o.flags, *target, o.help);
            } else {
                opt = cmd.add_option(o.flags, *target, o.help);
            }
            if constexpr (std::is_same_v<T,
                                         double>)  // nan or inf would silently switch a filter off
                opt->check(CLI::Validator(
                    [](std::string& v) {
                        char* end = nullptr;
                        const double x = std::strtod(v.c_str(), &end);
                        return std::isfinite(x) ? std::string()
                                                : "must be a finite number, got " + v;
                    },
                    "FINITE"));
            if (o.required) opt->required();
        },
        o.target);
}

void add_globals(CLI::App& cmd, GlobalOptions& g) {
    cmd.add_option("--set", g.sets, "override a config key: key.path=value (repeatable)");
    cmd.add_option("--seed", g.seed, "random seed (overrides simulation.seed / the detector seed)");
    cmd.add_option("--threads", g.threads, "worker threads (0 = all cores)")
        ->check(CLI::Range(0, 4096));
    cmd.add_option("--log-level", g.log_level, "trace, debug, info, warn, error, off");
    cmd.add_option("--log-file", g.log_file, "also write the log to this file");
    cmd.add_flag("-q,--quiet", g.quiet, "no progress bar, warnings and errors only");
    cmd.add_flag("--overwrite", g.overwrite, "replace existing outputs");
}

}  // namespace

int run_command_line(const std::vector<std::string>& args) {
    GlobalOptions g;
    g.command_line = "photongate";
    for (const std::string& a : args) g.command_line += " " + a;
    std::vector<CommandSpec> commands{simulate_command(g), detect_command(g),  points_command(g),
                                      dem_command(g),      compare_command(g), run_command(g),
                                      survey_command(g),   study_command(g),   replicate_command(g),
                                      validate_command(g), info_command(g)};

    CLI::App app{"photongate: laser-radar simulation and point-cloud products"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string(software_version()));
    const CommandSpec* chosen = nullptr;
    for (const CommandSpec& c : commands) {
        CLI::App* cmd = app.add_subcommand(c.name, c.summary);
        for (const OptionSpec& o : c.options) add_option(*cmd, o);
        add_globals(*cmd, g);
        cmd->callback([&chosen, &c] { chosen = &c; });
    }
    std::string help_topic;
    CLI::App* help = app.add_subcommand("help", "show help for a command");
    help->add_option("command", help_topic, "command name");
    help->callback([&] {
        for (const CommandSpec& c : commands)
            if (c.name == help_topic) {
                std::cout << app.get_subcommand(c.name)->help();
                return;
            }
        std::cout << app.help();
    });

    // CLI11 takes the arguments last to first.
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    try {
        app.parse(reversed);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        throw UsageError(
            fmt::format("{}\nrun 'photongate --help' or 'photongate help COMMAND'", e.what()));
    }
    if (!chosen) return 0;  // help
    if (mpi::World::distributed() && !chosen->splits_over_mpi_ranks)
        throw UsageError(fmt::format(
            "photongate {} runs on one process, not on {} MPI ranks (under mpirun/srun only "
            "simulate and study split their work); start it without mpirun",
            chosen->name, mpi::World::size()));
    // The LAZ converter (products/laz_io.h) from the environment: products/ reads none.
    products::LazConverter laz = products::default_laz_converter();
    auto env = [](const char* name) -> const char* {
        const char* v = std::getenv(name);
        return v && *v ? v : nullptr;
    };
    if (const char* v = env("PHOTONGATE_NODE")) laz.node = v;
    if (const char* v = env("PHOTONGATE_LAZ_CONVERTER")) laz.script = v;
    if (const char* v = env("PHOTONGATE_LAZ_NODE_MODULES")) laz.node_modules = v;
    if (const char* v = std::getenv("PATH")) laz.search_path = v;
    products::set_laz_converter(laz);
    const std::string log_file = g.log_file.empty() || mpi::World::rank() == 0
                                     ? g.log_file
                                     : fmt::format("{}.rank{}", g.log_file, mpi::World::rank());
    log::configure(
        g.quiet || mpi::World::rank() > 0 ? log::Level::kWarn : log::parse_level(g.log_level),
        log_file);
    return chosen->run();
}

}  // namespace photongate::app
