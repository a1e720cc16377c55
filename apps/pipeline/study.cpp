#include "apps/pipeline/study.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "apps/pipeline/hash.h"
#include "apps/pipeline/mpi_world.h"
#include "apps/pipeline/pipeline.h"
#include "apps/pipeline/report_page.h"
#include "products/plot.h"
#include "sim/core/check.h"
#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/core/text_file.h"

extern char** environ;

namespace photongate::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

struct Point {
    std::vector<std::pair<std::string, json>> params;  // key path → value
    std::vector<std::string> sets;                     // "key=value" for --set
    std::array<std::string, kStageCount> keys;
    uint64_t photons_per_pulse = 0, pulses = 0;
    fs::path dir;
    int status = -1;  // exit code of its run
    double wall_s = 0;
};

std::string set_value(const json& v) {
    return v.is_string() ? v.get<std::string>() : v.dump();
}

std::string value_label(const json& v) {
    if (v.is_string()) return v.get<std::string>();
    if (v.is_number_float()) return fmt::format("{:g}", v.get<double>());
    return v.dump();
}

struct StudySpec {
    fs::path pipeline;
    std::vector<std::string> param_names;  // in file order
    std::vector<Point> points;
    int parallel_runs = 0, threads_per_run = 0;
};

StudySpec read_study(const fs::path& file, std::vector<KeyDoc>* declared = nullptr) {
    ConfigDocument doc = ConfigDocument::load(file);
    ConfigReader r = doc.root();
    StudySpec s;
    s.pipeline = r.path("pipeline", "pipeline file each run starts from");
    const std::string mode =
        r.choice("mode", "product", {"product", "zip"}, "how parameter lists combine");
    s.parallel_runs = int(r.integer("parallel_runs", 0, Range::closed(0, 256),
                                    "runs at once (0 = from the core count)"));
    s.threads_per_run = int(r.integer("threads_per_run", 0, Range::closed(0, 4096),
                                      "threads of each run (0 = cores / parallel runs)"));
    const std::string params_text = r.raw("parameters");
    const std::string runs_text = r.raw("runs");
    doc.finish();
    if (declared) *declared = doc.declared_keys();
    if (params_text.empty() == runs_text.empty())
        throw ConfigError(
            file.string(), params_text.empty() ? "parameters" : "runs", "",
            "give exactly one of \"parameters\" (lists to sweep) and \"runs\" (a list of points)");
    auto fail = [&](const std::string& key, const std::string& value, const std::string& problem) {
        throw ConfigError(file.string(), key, value, problem);
    };
    if (!params_text.empty()) {
        const json p = json::parse(params_text);
        if (!p.is_object() || p.empty())
            fail("parameters", p.dump(), "must be an object of key path → list of values");
        std::vector<std::vector<json>> lists;
        for (const auto& [k, v] : p.items()) {
            if (!v.is_array() || v.empty())
                fail("parameters." + k, v.dump(), "must be a non-empty list of values");
            s.param_names.push_back(k);
            lists.push_back(std::vector<json>(v.begin(), v.end()));
        }
        if (mode == "zip") {
            for (size_t i = 1; i < lists.size(); ++i)
                if (lists[i].size() != lists[0].size())
                    fail("parameters." + s.param_names[i],
                         fmt::format("{} values", lists[i].size()),
                         fmt::format("mode \"zip\" needs lists of equal length ({})",
                                     lists[0].size()));
            for (size_t j = 0; j < lists[0].size(); ++j) {
                Point pt;
                for (size_t i = 0; i < lists.size(); ++i)
                    pt.params.push_back({s.param_names[i], lists[i][j]});
                s.points.push_back(std::move(pt));
            }
        } else {
            size_t total = 1;
            for (const auto& l : lists) total *= l.size();
            if (total > 100000)
                fail("parameters", fmt::format("{} points", total),
                     "the product must have at most 100000 points");
            for (size_t n = 0; n < total; ++n) {
                Point pt;
                size_t rest = n;
                for (size_t i = lists.size(); i-- > 0;) {  // the last parameter varies fastest
                    pt.params.insert(pt.params.begin(),
                                     {s.param_names[i], lists[i][rest % lists[i].size()]});
                    rest /= lists[i].size();
                }
                s.points.push_back(std::move(pt));
            }
        }
    } else {
        const json runs = json::parse(runs_text);
        if (!runs.is_array() || runs.empty())
            fail("runs", runs.dump(), "must be a non-empty list of {key path: value} objects");
        for (size_t i = 0; i < runs.size(); ++i) {
            if (!runs[i].is_object())
                fail(fmt::format("runs[{}]", i), runs[i].dump(),
                     "must be an object {key path: value}");
            Point pt;
            for (const auto& [k, v] : runs[i].items()) {
                pt.params.push_back({k, v});
                if (std::find(s.param_names.begin(), s.param_names.end(), k) == s.param_names.end())
                    s.param_names.push_back(k);
            }
            s.points.push_back(std::move(pt));
        }
    }
    for (auto& pt : s.points)
        for (const auto& [k, v] : pt.params) pt.sets.push_back(k + "=" + set_value(v));
    return s;
}

// ---- child processes ----

// The environment of a run: this one's, less the MPI launcher's variables, so that a run
// started by a study that is itself an MPI rank is a plain process, not a new rank.
std::vector<char*> child_environment() {
    static std::vector<std::string> kept;
    if (kept.empty())
        for (char** e = environ; *e; ++e) {
            const std::string v = *e;
            if (v.rfind("OMPI_", 0) == 0 || v.rfind("PMIX_", 0) == 0 || v.rfind("PMI_", 0) == 0 ||
                v.rfind("PRTE_", 0) == 0)
                continue;
            kept.push_back(v);
        }
    std::vector<char*> env;
    for (auto& v : kept) env.push_back(v.data());
    env.push_back(nullptr);
    return env;
}

pid_t spawn_run(const Point& pt, const StudySpec& s, const StudyOptions& opt, int threads) {
    const std::string binary = photongate_binary().string();
    std::vector<std::string> args = {binary,
                                     "run",
                                     s.pipeline.string(),
                                     "-o",
                                     pt.dir.string(),
                                     "--cache",
                                     (opt.output_dir / "cache").string(),
                                     "--threads",
                                     std::to_string(threads),
                                     "-q",
                                     "--overwrite"};
    if (opt.seed) args.insert(args.end(), {"--seed", std::to_string(*opt.seed)});
    for (const auto& set : opt.sets) args.insert(args.end(), {"--set", set});
    for (const auto& set : pt.sets) args.insert(args.end(), {"--set", set});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string log = (pt.dir / "log.txt").string();
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    pid_t pid = -1;
    std::vector<char*> env = child_environment();
    const int rc = posix_spawn(&pid, binary.c_str(), &fa, nullptr, argv.data(), env.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw InputError(binary, fmt::format("cannot start a run: {}", std::strerror(rc)));
    return pid;
}

// ---- results ----

std::string csv_cell(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

std::string num(const json& j, const char* key) {
    if (!j.contains(key) || j[key].is_null()) return "";
    if (j[key].is_number()) return fmt::format("{:.6g}", j[key].get<double>());
    return j[key].is_string() ? j[key].get<std::string>() : j[key].dump();
}

double num_or_nan(const json& j, const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

struct Row {
    double rmse = std::nan(""), predicted = std::nan(""), total_s = std::nan("");
};

// A key's last name for a legend, with the array indices after it: "start_enu_m.2" for
// "scene.platform.flight_lines.0.start_enu_m.2".
std::string short_key(const std::string& key) {
    size_t end = key.size();
    while (true) {
        const size_t dot = key.rfind('.', end - 1);
        const std::string part = key.substr(dot == std::string::npos ? 0 : dot + 1,
                                            end - (dot == std::string::npos ? 0 : dot + 1));
        const bool index = !part.empty() && std::all_of(part.begin(), part.end(), [](char c) {
            return std::isdigit(static_cast<unsigned char>(c));
        });
        if (!index || dot == std::string::npos || dot == 0)
            return key.substr(dot == std::string::npos ? 0 : dot + 1);
        end = dot;
    }
}

void write_plots(const StudySpec& s, const std::vector<Row>& rows, const fs::path& dir,
                 const std::vector<products::FigureFormat>& formats) {
    using products::PlotSeries;
    using products::PlotSpec;
    // RMSEz against each swept parameter; one line per combination of the other parameters.
    for (size_t pi = 0; pi < s.param_names.size(); ++pi) {
        const std::string& name = s.param_names[pi];
        bool numeric = true;
        std::vector<std::string> categories;
        for (const auto& pt : s.points)
            for (const auto& [k, v] : pt.params)
                if (k == name) {
                    numeric = numeric && v.is_number();
                    if (std::find(categories.begin(), categories.end(), value_label(v)) ==
                        categories.end())
                        categories.push_back(value_label(v));
                }
        std::map<std::string, PlotSeries> groups, predicted;
        std::vector<std::string> order;
        for (size_t i = 0; i < s.points.size(); ++i) {
            std::string others;
            double x = std::nan("");
            bool has = false;
            for (const auto& [k, v] : s.points[i].params) {
                if (k == name) has = true;
                if (k == name) {
                    x = numeric ? v.get<double>()
                                : double(std::find(categories.begin(), categories.end(),
                                                   value_label(v)) -
                                         categories.begin());
                } else {
                    others += (others.empty() ? "" : ", ") + short_key(k) + " " + value_label(v);
                }
            }
            if (!has) continue;  // a "runs" point that leaves this parameter out
            if (!groups.count(others)) order.push_back(others);
            PlotSeries& g = groups[others];
            g.label = others.empty() ? "measured" : others;
            g.x.push_back(x), g.y.push_back(rows[i].rmse);
            if (!numeric)
                g.point_labels.push_back(std::isfinite(x) ? categories[size_t(x)]
                                                          : std::string("(unset)"));
            PlotSeries& q = predicted[others];
            q.label =
                (others.empty() ? std::string("") : others + ", ") + "predicted (error budget)";
            q.x.push_back(x), q.y.push_back(rows[i].predicted);
            q.markers = false, q.line = true, q.dashed = true;
        }
        PlotSpec spec;
        spec.title = "DEM RMSEz vs " + name;
        spec.x_label = numeric ? name : name + " (categories)";
        spec.y_label = "RMSEz (m)";
        int colour = 0;
        for (const auto& o : order) {
            PlotSeries g = groups[o];
            // Sort by x so the line runs left to right.
            std::vector<size_t> idx(g.x.size());
            for (size_t k = 0; k < idx.size(); ++k) idx[k] = k;
            std::stable_sort(idx.begin(), idx.end(),
                             [&](size_t a, size_t b) { return g.x[a] < g.x[b]; });
            PlotSeries sorted = g;
            for (size_t k = 0; k < idx.size(); ++k) {
                sorted.x[k] = g.x[idx[k]], sorted.y[k] = g.y[idx[k]];
                if (!g.point_labels.empty()) sorted.point_labels[k] = g.point_labels[idx[k]];
            }
            sorted.colour = colour;
            spec.series.push_back(sorted);
            PlotSeries q = predicted[o];
            std::vector<size_t> qi(q.x.size());
            for (size_t k = 0; k < qi.size(); ++k) qi[k] = k;
            std::stable_sort(qi.begin(), qi.end(),
                             [&](size_t a, size_t b) { return q.x[a] < q.x[b]; });
            PlotSeries qs = q;
            for (size_t k = 0; k < qi.size(); ++k) qs.x[k] = q.x[qi[k]], qs.y[k] = q.y[qi[k]];
            q = qs;
            q.colour = colour;
            if (std::any_of(q.y.begin(), q.y.end(), [](double v) { return std::isfinite(v); }))
                spec.series.push_back(q);
            colour = (colour + 1) % 10;
        }
        std::string file = name;
        for (char& c : file)
            if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
        products::render_plot(spec).save_all(dir / ("rmse_vs_" + file), formats);
    }
    // Cost against error, and the Pareto front (runs no other run beats on both).
    PlotSpec spec;
    spec.title = "run time vs DEM RMSEz, and the Pareto front";
    spec.x_label = "run time, all stages (s)";
    spec.y_label = "RMSEz (m)";
    PlotSeries all;
    all.label = "runs";
    all.line = false;
    std::vector<double> xs, ys;
    for (size_t i = 0; i < rows.size(); ++i) {
        xs.push_back(rows[i].total_s), ys.push_back(rows[i].rmse);
        all.x.push_back(rows[i].total_s), all.y.push_back(rows[i].rmse);
        all.point_labels.push_back(fmt::format("{}", i));
    }
    spec.series.push_back(all);
    PlotSeries front;
    front.label = "Pareto front";
    for (size_t i : pareto_front(xs, ys)) front.x.push_back(xs[i]), front.y.push_back(ys[i]);
    front.markers = false;
    spec.series.push_back(front);
    products::render_plot(spec).save_all(dir / "time_vs_rmse", formats);
}

}  // namespace

std::vector<size_t> pareto_front(std::span<const double> x, std::span<const double> y) {
    PG_CHECK_OP(x.size(), ==, y.size());
    std::vector<size_t> order;
    for (size_t i = 0; i < x.size(); ++i)
        if (!std::isnan(x[i]) && !std::isnan(y[i])) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return x[a] != x[b] ? x[a] < x[b] : y[a] != y[b] ? y[a] < y[b] : a < b;
    });
    // Sweeping in x order, a point is on the front iff its y beats every earlier y, or it is an
    // exact duplicate of the last point taken.
    std::vector<size_t> front;
    for (size_t i : order) {
        if (front.empty() || y[i] < y[front.back()] ||
            (x[i] == x[front.back()] && y[i] == y[front.back()]))
            front.push_back(i);
    }
    return front;
}

std::vector<KeyDoc> study_declared_keys(const fs::path& file) {
    std::vector<KeyDoc> keys;
    read_study(file, &keys);
    return keys;
}

int run_study(const StudyOptions& opt) {
    using mpi::World;
    const bool lead = World::rank() == 0;  // prepares the directory, writes the results
    StudySpec s;
    const fs::path& out = opt.output_dir;
    std::error_code ec;
    World::collectively("study (setup)", [&] {
        s = read_study(opt.study_file);
        if (!lead) return;
        if (fs::exists(out, ec) && !fs::is_empty(out, ec) && !fs::exists(out / "study.json", ec) &&
            !opt.overwrite)
            throw UsageError(out.string() +
                             " exists and is not a photongate study directory (no study.json); "
                             "pass --overwrite to use it");
        if (opt.force) {  // recompute everything: drop the cache and the runs once, not per child
            fs::remove_all(out / "cache", ec);
            fs::remove_all(out / "runs", ec);
        }
        fs::create_directories(out / "runs", ec);
        if (ec)
            throw InputError(out.string(), "cannot create the output directory: " + ec.message());
    });

    // Load and check every point first: a bad key in point 17 fails now, not after an hour.
    const int width = int(std::max<size_t>(3, std::to_string(s.points.size() - 1).size()));
    World::collectively("study (points)", [&] {
        for (size_t i = 0; i < s.points.size(); ++i) {
            Point& pt = s.points[i];
            try {
                std::vector<std::string> sets = opt.sets;
                sets.insert(sets.end(), pt.sets.begin(), pt.sets.end());
                const Pipeline p = Pipeline::load(s.pipeline, sets, opt.seed);
                for (int k = 0; k < kStageCount; ++k) pt.keys[size_t(k)] = p.key(StageId(k));
                pt.photons_per_pulse = p.photons_per_pulse();
                pt.pulses = p.pulses();
            } catch (const Error& e) {
                std::string where;
                for (const auto& set : pt.sets) where += " --set " + set;
                throw UsageError(fmt::format("study point {} ({}): {}", i,
                                             where.empty() ? "no overrides" : where.substr(1),
                                             e.what()));
            }
            pt.dir = out / "runs" / fmt::format("{:0{}}", i, width);
            if (lead) fs::create_directories(pt.dir, ec);
        }
    });
    // Cores of this rank: all of the machine's, shared with the other ranks on it.
    const int cores = opt.threads > 0
                          ? opt.threads
                          : std::max(1, int(std::max(1u, std::thread::hardware_concurrency())) /
                                            World::local_size());
    int parallel =
        std::min<int>(s.parallel_runs > 0 ? s.parallel_runs : cores, int(s.points.size()));
    parallel = std::max(1, parallel);
    const int threads = s.threads_per_run > 0 ? s.threads_per_run : std::max(1, cores / parallel);
    if (lead) {
        json j;
        j["study"] = opt.study_file.string();
        j["pipeline"] = s.pipeline.string();
        j["parameters"] = s.param_names;
        json pts = json::array();
        for (const auto& pt : s.points) {
            json p;
            for (const auto& [k, v] : pt.params) p[k] = v;
            pts.push_back({{"dir", fs::relative(pt.dir, out).string()},
                           {"parameters", p},
                           {"simulate_key", pt.keys[0]}});
        }
        j["points"] = pts;
        write_text_atomic(out / "study.json", j.dump(2) + "\n");
    }
    log::info("study", "{} runs of {} ({} at a time, {} threads each{}); cache {}", s.points.size(),
              s.pipeline.string(), parallel, threads,
              World::distributed() ? fmt::format(", on each of {} MPI ranks", World::size()) : "",
              (out / "cache").string());

    // Runs the points `mine` (indices), `parallel` at a time.
    // Schedule. A point may start when no running point is computing one of its stage keys. On
    // start it claims the keys that have no cache entry yet; a claim ends when the entry appears
    // (the owner published the stage) or the owner exits, so a sweep over detector keys runs its
    // detect stages in parallel once the shared simulation is in the cache.
    const fs::path cache = out / "cache";
    auto cached = [&](int stage, const std::string& key) {
        return fs::exists(cache / stage_name(StageId(stage)) / key / "entry.json");
    };
    auto run_points = [&](const std::vector<size_t>& mine) {
        std::map<std::string, std::pair<int, pid_t>> busy;  // key → (stage, owner)
        std::map<pid_t, size_t> running;
        std::vector<std::chrono::steady_clock::time_point> started(s.points.size());
        size_t finished = 0;
        std::vector<bool> launched(s.points.size(), false);
        auto stop_all = [&] {
            for (const auto& [pid, i] : running) ::kill(pid, SIGTERM);
            for (const auto& [pid, i] : running) {
                int st = 0;
                ::waitpid(pid, &st, 0);
            }
            running.clear();
        };
        while (finished < mine.size()) {
            for (size_t i : mine) {
                if (int(running.size()) >= parallel) break;
                if (launched[i]) continue;
                const auto& keys = s.points[i].keys;
                if (std::any_of(keys.begin(), keys.end(),
                                [&](const std::string& k) { return busy.count(k); }))
                    continue;
                started[i] = std::chrono::steady_clock::now();
                pid_t pid;
                try {
                    pid = spawn_run(s.points[i], s, opt, threads);
                } catch (...) {
                    stop_all();
                    throw;
                }
                for (int k = 0; k < kStageCount; ++k)
                    if (!cached(k, keys[size_t(k)])) busy[keys[size_t(k)]] = {k, pid};
                running[pid] = i;
                launched[i] = true;
            }
            // Our runs only: the process may have other children (a Python host's).
            int status = 0;
            pid_t pid = 0;
            for (const auto& [child, index] : running) {
                const pid_t got = ::waitpid(child, &status, WNOHANG);
                if (got != 0) {
                    pid = got;
                    break;
                }
            }
            if (pid < 0 && errno != EINTR) {
                stop_all();
                throw InputError("study",
                                 "lost track of its runs: " + std::string(std::strerror(errno)));
            }
            if (pid <= 0) {
                for (auto it = busy.begin(); it != busy.end();)
                    it = cached(it->second.first, it->first) ? busy.erase(it) : std::next(it);
                std::this_thread::sleep_for(std::chrono::milliseconds(100));
                continue;
            }
            auto it = running.find(pid);
            if (it == running.end()) continue;
            Point& pt = s.points[it->second];
            pt.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            pt.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                      started[it->second])
                            .count();
            for (auto b = busy.begin(); b != busy.end();)
                b = b->second.second == pid ? busy.erase(b) : std::next(b);
            ++finished;
            if (pt.status == 0)
                log::info("study", "[{}/{}] {} done in {:.1f} s", finished, mine.size(),
                          pt.dir.filename().string(), pt.wall_s);
            else
                log::error("study", "[{}/{}] {} failed (exit {}); see {}", finished, mine.size(),
                           pt.dir.filename().string(), pt.status, (pt.dir / "log.txt").string());
            running.erase(it);
        }
    };
    std::vector<size_t> all(s.points.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    if (!World::distributed()) {
        run_points(all);
    } else {
        // Over MPI ranks, in two rounds split by index: first one point per distinct simulation
        // (each simulation is computed once, on one rank), then every other point, which finds
        // its simulation in the cache. The cache is on the file system the ranks share.
        std::vector<size_t> leaders, rest;
        std::set<std::string> seen;
        for (size_t i : all)
            (seen.insert(s.points[i].keys[0]).second ? leaders : rest).push_back(i);
        for (const auto* round : {&leaders, &rest}) {
            std::vector<size_t> mine;
            for (size_t j = World::rank(); j < round->size(); j += size_t(World::size()))
                mine.push_back((*round)[j]);
            World::collectively("study (runs)", [&] { run_points(mine); });
        }
        // Each point ran on one rank: the sums are its exit status (+1, 0 = not here) and time.
        std::vector<int64_t> status(s.points.size(), 0);
        std::vector<double> wall(s.points.size(), 0.0);
        for (size_t i : all)
            if (s.points[i].status >= 0)
                status[i] = s.points[i].status + 1, wall[i] = s.points[i].wall_s;
        World::sum(status);
        World::sum(wall);
        for (size_t i : all) s.points[i].status = int(status[i]) - 1, s.points[i].wall_s = wall[i];
        if (!lead)
            return int(std::count_if(s.points.begin(), s.points.end(),
                                     [](const Point& p) { return p.status != 0; }));
    }

    // results.csv
    std::vector<Row> rows(s.points.size());
    std::string csv = "run";
    for (const auto& n : s.param_names) csv += "," + csv_cell(n);
    csv +=
        ",status,rmse_m,nmad_m,bias_m,std_m,mae_m,p95_abs_m,coverage,n_cells,quality_level,density_"
        "pts_m2,"
        "predicted_rmse_m,predicted_low_m,predicted_high_m,photons_per_pulse,pulses,simulate_s,"
        "detect_s,points_s,"
        "dem_s,compare_s,total_s,reused_stages\n";
    int failed = 0;
    for (size_t i = 0; i < s.points.size(); ++i) {
        const Point& pt = s.points[i];
        csv += fs::relative(pt.dir, out).string();
        for (const auto& n : s.param_names) {
            std::string v;
            for (const auto& [k, val] : pt.params)
                if (k == n) v = value_label(val);
            csv += "," + csv_cell(v);
        }
        const auto manifest = read_json_file(pt.dir / "manifest.json");
        const auto report = read_json_file(pt.dir / "report" / "report.json");
        const bool ok = pt.status == 0 && manifest && manifest->value("complete", false);
        failed += !ok;
        csv += ok ? ",ok" : fmt::format(",failed (exit {})", pt.status);
        const json r = report && ok ? *report : json::object();
        for (const char* k : {"rmse_m", "nmad_m", "bias_m", "std_m", "mae_m", "p95_abs_m",
                              "coverage", "n_cells", "quality_level"})
            csv += "," + csv_cell(num(r, k));
        const json m = manifest && ok ? *manifest : json::object();
        csv += "," + num(m, "density_pts_m2");
        const json b = m.contains("error_budget") && m["error_budget"].is_object()
                           ? m["error_budget"]
                           : json::object();
        csv += "," + num(b, "predicted_rmse_m");
        if (b.contains("band_m") && b["band_m"].is_array())
            csv += fmt::format(",{:.6g},{:.6g}", b["band_m"][0].get<double>(),
                               b["band_m"][1].get<double>());
        else
            csv += ",,";
        csv += fmt::format(",{},{}", pt.photons_per_pulse, pt.pulses);
        double total = 0;
        std::string reused;
        for (int k = 0; k < kStageCount; ++k) {
            const char* name = stage_name(StageId(k));
            const json st = m.contains("stages") && m["stages"].contains(name) ? m["stages"][name]
                                                                               : json::object();
            const double w = num_or_nan(st, "wall_s");
            csv += std::isfinite(w) ? fmt::format(",{:.3f}", w) : ",";
            if (std::isfinite(w)) total += w;
            if (st.value("status", "") == "reused" || st.value("status", "") == "cached")
                reused += (reused.empty() ? "" : " ") + std::string(name);
        }
        csv += ok ? fmt::format(",{:.3f}", total) : ",";
        csv += "," + csv_cell(reused) + "\n";
        rows[i].rmse = num_or_nan(r, "rmse_m");
        rows[i].predicted = num_or_nan(b, "predicted_rmse_m");
        rows[i].total_s = ok ? total : std::nan("");
    }
    write_text_atomic(out / "results.csv", csv);
    write_plots(s, rows, out, opt.figures);
    write_study_page(out);
    fmt::print(
        "{}: {} runs, {} failed; report.html, results.csv, time_vs_rmse.png and rmse_vs_*.png\n",
        out.string(), s.points.size(), failed);
    for (size_t i = 0; i < s.points.size(); ++i) {
        std::string p;
        for (const auto& [k, v] : s.points[i].params)
            p += fmt::format("{}{}={}", p.empty() ? "" : " ", k, value_label(v));
        fmt::print(
            "  {}  {}  RMSEz {}  predicted {}  {:.1f} s\n", s.points[i].dir.filename().string(), p,
            std::isfinite(rows[i].rmse) ? fmt::format("{:.4f} m", rows[i].rmse) : "n/a",
            std::isfinite(rows[i].predicted) ? fmt::format("{:.4f} m", rows[i].predicted) : "n/a",
            rows[i].total_s);
    }
    return failed;
}

}  // namespace photongate::app
