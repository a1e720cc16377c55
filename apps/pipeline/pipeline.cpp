#include "apps/pipeline/pipeline.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/common.hpp>
#include <glm/exponential.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/pipeline/hash.h"
#include "apps/pipeline/pipeline_inputs.h"
#include "apps/pipeline/report_page.h"
#include "detect/detect_stage.h"
#include "detect/range_calibration.h"
#include "products/compare_stage.h"
#include "products/las_io.h"
#include "products/raster_io_raster.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "sim/core/text_file.h"
#include "sim/core/version.h"
#include "sim/sim_records.h"
#include "sim/sim_stage.h"

namespace photongate::app {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

// ---- reading the pipeline file ----

// "scene": "file.json" or an inline object → its document (paths relative to the pipeline).
ConfigDocument sub_document(ConfigReader& root, const std::string& key,
                            const fs::path& pipeline_file, std::vector<InputFile>& files) {
    const std::string text = root.raw(key);
    if (text.empty()) root.fail(key, "is required: a file name or an inline object");
    const json v = json::parse(text);
    if (v.is_string()) {
        fs::path p = v.get<std::string>();
        if (p.empty()) root.fail(key, "must be a non-empty path");
        if (p.is_relative()) p = pipeline_file.parent_path() / p;
        p = p.lexically_normal();
        std::error_code ec;
        if (!fs::is_regular_file(p, ec))
            throw ConfigError(pipeline_file.string(), key, v.dump(), "no such file: " + p.string());
        files.push_back({key, p, sha256_file(p)});
        return ConfigDocument::load(p);
    }
    if (!v.is_object()) root.fail(key, "must be a file name or an object ({...})");
    return ConfigDocument::from_text(text, pipeline_file.string() + " (" + key + ")",
                                     pipeline_file.parent_path());
}

// The scene's only DEM, which is then the natural truth for the DEM.
std::optional<fs::path> scene_truth_dem(const sim::SimConfig& cfg) {
    std::optional<fs::path> found;
    int dems = 0;
    for (const auto& g : cfg.scene.geometry)
        if (const auto* d = std::get_if<sim::DemGeometry>(&g)) {
            ++dems;
            if (d->height_offset_m == 0.0) found = d->path;
        }
    return dems == 1 ? found : std::nullopt;
}

const std::string& binary_fingerprint() {
    static const std::string fp = [] {
        try {
            return sha256_file(photongate_binary());
        } catch (const Error&) {
            return std::string(software_version());
        }
    }();
    return fp;
}

std::string hash_files(Sha256& h, const std::vector<InputFile>& files) {
    for (const auto& f : files) h.field(f.role).field(f.sha256);
    return h.hex();
}

// ---- memory and time ----

// Peak resident set since the last reset (VmHWM), MiB; Linux resets it on "5" > clear_refs.
void reset_peak_rss() {
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
}
double peak_rss_mib() {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_maxrss) / 1024.0;
}

// ---- files ----

}  // namespace

std::optional<json> read_json_file(const fs::path& path) {
    const auto text = read_text(path);
    if (!text) return std::nullopt;
    try {
        return json::parse(*text);
    } catch (const json::exception&) {
        return std::nullopt;
    }
}

namespace {

// An output as the manifest records it: size, time and content (SHA-256). Re-use compares all
// three, so a file damaged in place, even with its size and time kept, is recomputed.
// `sha` when the content's hash is already known (each output is hashed once per run).
json file_stamp(const fs::path& p, std::string sha = {}) {
    std::error_code ec;
    const auto size = fs::file_size(p, ec);
    if (ec) return json();
    const auto t = fs::last_write_time(p, ec).time_since_epoch().count();
    if (sha.empty()) try {
            sha = sha256_file(p);
        } catch (const Error&) {
            return json();  // unreadable: not re-usable
        }
    return json{{"bytes", size}, {"mtime", int64_t(t)}, {"sha256", sha}};
}

// Every file a stage can write, whatever its options.
std::vector<std::string> all_stage_outputs(StageId s) {
    switch (s) {
        case StageId::kSimulate:
            return {"cube.h5"};
        case StageId::kDetect:
            return {"detections.h5"};
        case StageId::kPoints:
            return {"points.las", "points.las.json"};
        case StageId::kDem:
            return {"dem.tif", "dsm.tif"};
        case StageId::kCompare:
            return {"report/error_map.tif",       "report/error_map.png",
                    "report/error_map.svg",       "report/error_map.pdf",
                    "report/error_histogram.png", "report/error_histogram.svg",
                    "report/error_histogram.pdf", "report/report.json"};
    }
    return {};
}

// The files a stage writes with these options.
std::vector<std::string> stage_outputs(StageId s, const PipelineInputs& in) {
    std::vector<std::string> out = all_stage_outputs(s);
    if (!in.dsm) std::erase(out, std::string("dsm.tif"));
    for (products::FigureFormat f : {products::FigureFormat::kSvg, products::FigureFormat::kPdf})
        if (std::find(in.figures.begin(), in.figures.end(), f) == in.figures.end())
            std::erase_if(out, [&](const std::string& o) {
                return o.ends_with(products::figure_format_name(f));
            });
    return out;
}

// Removes the files and any .partial a writer left of them (a dsm.tif of an earlier config does
// not survive next to a new dem.tif).
void remove_outputs(const fs::path& dir, const std::vector<std::string>& outs) {
    std::error_code ec;
    for (const auto& o : outs) fs::remove(dir / o, ec), fs::remove(dir / (o + ".partial"), ec);
}

// An exclusive lock on OUTDIR/.lock for the life of a run: two runs into one directory would
// overwrite each other's partial files.
class DirLock {
  public:
    explicit DirLock(const fs::path& dir) : path_(dir / ".lock") {
        fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd_ < 0)
            throw InputError(path_.string(),
                             std::string("cannot open the run lock: ") + std::strerror(errno));
        if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
            ::close(fd_);
            throw InputError(dir.string(),
                             "another photongate run is writing into this directory (" +
                                 path_.string() + " is locked); wait for it or use another -o");
        }
    }
    ~DirLock() {
        ::flock(fd_, LOCK_UN);
        ::close(fd_);
    }
    DirLock(const DirLock&) = delete;
    DirLock& operator=(const DirLock&) = delete;

  private:
    fs::path path_;
    int fd_ = -1;
};

// Hard link (same file system) or copy.
void link_or_copy(const fs::path& from, const fs::path& to) {
    std::error_code ec;
    fs::create_directories(to.parent_path(), ec);
    fs::remove(to, ec);
    fs::create_hard_link(from, to, ec);
    if (!ec) return;
    fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
    if (ec)
        throw InputError(to.string(),
                         "cannot link or copy from " + from.string() + ": " + ec.message());
}

class Manifest {
  public:
    Manifest(fs::path dir) : path_(dir / "manifest.json") {
        if (auto j = read_json_file(path_);
            j && j->contains("stages") && (*j)["stages"].is_object())
            old_ = (*j)["stages"];
    }
    // The old entry of a stage when it has this key and its outputs are unchanged.
    std::optional<json> reusable(StageId s, const std::string& key, const fs::path& dir) const {
        const char* name = stage_name(s);
        if (!old_.contains(name)) return std::nullopt;
        const json& e = old_[name];
        if (!e.is_object() || !e.contains("key") || !e["key"].is_string() || e["key"] != key)
            return std::nullopt;
        if (!e.contains("outputs") || !e["outputs"].is_object() ||
            e.value("status", "") == "skipped")
            return std::nullopt;
        for (const auto& [file, stamp] : e["outputs"].items()) {
            // Size and time first: a changed one needs no hashing to be refused.
            std::error_code ec;
            if (!stamp.is_object() || !stamp.contains("sha256") || !stamp.contains("bytes") ||
                !stamp["bytes"].is_number_unsigned() || !stamp.contains("mtime") ||
                !stamp["mtime"].is_number_integer() ||
                fs::file_size(dir / file, ec) != stamp["bytes"].get<uint64_t>() || ec ||
                int64_t(fs::last_write_time(dir / file, ec).time_since_epoch().count()) !=
                    stamp["mtime"].get<int64_t>() ||
                ec)
                return std::nullopt;
            if (file_stamp(dir / file) != stamp) {
                log::warn(
                    "run",
                    "{}: its content changed since {} wrote it (SHA-256 differs): recomputing",
                    (dir / file).string(), name);
                return std::nullopt;
            }
        }
        return e;
    }
    json doc;  // what is written
    json old_stages() const { return old_; }

    void write() const { write_text_atomic(path_, doc.dump(2) + "\n"); }

  private:
    fs::path path_;
    json old_ = json::object();
};

// ---- the stages ----

struct StageResult {
    std::string throughput;
    std::optional<std::string> report_json;
};

// What the manifest says of a detections file beyond its stage entry: the receiver calibration
// the points are corrected with, and the navigation error this run realised (reported − true
// body position over the pulses; its mean up component is the DEM bias it causes).
void record_detections(const fs::path& path, json& m) {
    const h5::File f = h5::File::open(path);
    m["range_calibration"] = json::parse(detect::read_calibration(f).to_json());
    const std::vector<sim::PulseRecord> pulses =
        sim::read_pulse_table(f, uint64_t(f.attr_int("n_pulses")));
    glm::dvec3 sum(0), sum2(0);
    for (const auto& r : pulses) {
        const glm::dvec3 e = r.reported_position_enu - r.platform_position_enu;
        sum += e, sum2 += e * e;
    }
    const double n = double(std::max<size_t>(1, pulses.size()));
    const glm::dvec3 mean = sum / n,
                     sd = glm::sqrt(glm::max(glm::dvec3(0), sum2 / n - mean * mean));
    m["navigation_error_realised"] = {
        {"pulses", pulses.size()},
        {"mean_enu_m", {mean.x, mean.y, mean.z}},
        {"std_enu_m", {sd.x, sd.y, sd.z}},
        {"meaning", "reported minus true body position over the run's pulses"}};
}

StageResult run_stage(StageId s, const PipelineInputs& in, const RunOptions& opt,
                      const fs::path& dir, RunSummary& summary) {
    StageResult r;
    const bool bars = opt.progress;
    switch (s) {
        case StageId::kSimulate: {
            Progress progress("simulate", "pulses", in.sim.total_pulses(), bars);
            sim::SimulateOptions so{dir / "cube.h5", opt.threads};
            // An interrupted run's simulate stage continues from its journal (the same
            // resolved scene and program give the same cube); another scene's is replaced.
            so.resume = ResumeMode::kContinueIfSame;
            so.input_files = files_identity(in.scene_doc->paths_read());
            const sim::SimulateStats st =
                sim::run_simulate(in.sim, in.scene_doc->dump(), so, progress);
            progress.finish();
            const double t = std::max(1e-9, st.wall_s - st.setup_s);
            // The cost model in one line (photongate simulate logs it in full).
            const uint64_t rays = st.forward.rays + st.capture.samples + st.capture.shadow_rays;
            r.throughput = fmt::format(
                "{:.3g} pulses/s, {:.3g} photons/s, {:.3g} rays/s ({} photon, {} pixel-sample, "
                "{} shadow), {:.3g} us/pulse, writer {:.2f} s, indirect skipped on {} pulses",
                st.pulses / t, st.forward.launched / t, rays / t, st.forward.rays,
                st.capture.samples, st.capture.shadow_rays,
                1e6 * t / std::max<uint64_t>(1, st.pulses), st.write_s, st.indirect_skipped);
            log::info("run", "simulate: {} pulses, {:.6g} expected counts/pulse", st.pulses,
                      st.total_counts / std::max<uint64_t>(1, st.pulses));
            break;
        }
        case StageId::kDetect: {
            Progress progress("detect", "pulses", in.sim.total_pulses(), bars);
            detect::DetectOptions dop{dir / "cube.h5", dir / "detections.h5", opt.threads};
            dop.resume = ResumeMode::kContinueIfSame;  // as the simulate stage's
            const detect::DetectStats st =
                detect::run_detect(in.detector, in.detector_doc->dump(), dop, progress);
            progress.finish();
            r.throughput = fmt::format("{:.3g} pulses/s", st.pulses / std::max(1e-9, st.wall_s));
            log::info("run", "detect ({}): {} detections", detect::mode_name(in.detector),
                      st.detections);
            break;
        }
        case StageId::kPoints: {
            products::PointsOptions po = in.points;
            po.detections = dir / "detections.h5";
            po.output = dir / "points.las";
            Progress progress("points", "detections", 0, false);
            const products::PointsStats st = products::run_points(po, progress);
            r.throughput = fmt::format("{:.3g} points/s", st.points / std::max(1e-9, st.wall_s));
            log::info("run", "points: {} points ({}), {} noise, {} ground", st.points, st.crs_name,
                      st.noise_removed, st.ground);
            break;
        }
        case StageId::kDem: {
            products::DemOptions d = in.dem;
            d.input = dir / "points.las";
            d.output = dir / "dem.tif";
            const auto t0 = std::chrono::steady_clock::now();
            const products::DemStats st = products::run_dem(d);
            if (in.dsm) {
                d.output = dir / "dsm.tif";
                d.dsm = true;
                products::run_dem(d);
            }
            const double t =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            r.throughput = fmt::format("{:.3g} points/s", st.points_read / std::max(1e-9, t));
            log::info("run", "dem: {} of {} points ({}) -> {} x {} cells", st.points_used,
                      st.points_read, st.selection, st.cols, st.rows);
            break;
        }
        case StageId::kCompare: {
            products::CompareOptions c{dir / "dem.tif", *in.truth, dir / "report",
                                       in.density_pts_m2, in.figures};
            if (!c.density_pts_m2) c.density_pts_m2 = summary.density_pts_m2;
            const products::CompareResult res = products::run_compare(c);
            r.report_json = res.report_json;
            r.throughput = fmt::format("{} cells", res.report.overall.n_cells);
            break;
        }
    }
    return r;
}

double measured_density(const fs::path& las, const fs::path& dem) {
    products::LasReader reader(las);
    return products::first_return_density(reader.read_all(), products::read_raster(dem.string()));
}

}  // namespace

// ---- Pipeline ----

Pipeline::Pipeline() : in_(std::make_unique<PipelineInputs>()) {}
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;
Pipeline::~Pipeline() = default;

const std::string& Pipeline::key(StageId s) const {
    return in_->keys[size_t(s)];
}
bool Pipeline::has_compare() const {
    return in_->truth.has_value();
}
uint64_t Pipeline::photons_per_pulse() const {
    return in_->sim.simulation.photons_per_pulse;
}
uint64_t Pipeline::pulses() const {
    return in_->sim.total_pulses();
}

Pipeline Pipeline::load(const fs::path& file, const std::vector<std::string>& sets,
                        std::optional<int64_t> seed) {
    Pipeline p;
    PipelineInputs& in = *p.in_;
    in.file = file;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw InputError(file.string(), "no such pipeline file");
    in.pipeline_doc = std::make_unique<ConfigDocument>(ConfigDocument::load(file));
    std::vector<std::string> scene_sets, detector_sets;
    for (const auto& s : sets) {
        if (s.rfind("scene.", 0) == 0)
            scene_sets.push_back(s.substr(6));
        else if (s.rfind("detector.", 0) == 0)
            detector_sets.push_back(s.substr(9));
        else
            in.pipeline_doc->apply_override(s);
    }
    ConfigReader root = in.pipeline_doc->root();
    in.scene_doc = std::make_unique<ConfigDocument>(sub_document(root, "scene", file, in.files));
    in.detector_doc =
        std::make_unique<ConfigDocument>(sub_document(root, "detector", file, in.files));
    std::optional<int64_t> pipeline_seed;
    if (root.optional("seed"))
        pipeline_seed = root.integer("seed", std::nullopt, Range::closed(0, 9.007199254740992e15),
                                     "seed of the simulation and the detector (overrides theirs)");
    if (seed) pipeline_seed = seed;
    if (pipeline_seed) {
        in.scene_doc->apply_override("simulation.seed=" + std::to_string(*pipeline_seed));
        in.detector_doc->apply_override("seed=" + std::to_string(*pipeline_seed));
    }
    for (const auto& s : scene_sets) in.scene_doc->apply_override(s);
    for (const auto& s : detector_sets) in.detector_doc->apply_override(s);

    in.points = read_points_section(root.optional_child("points", "points stage options"));
    read_dem_section(root.optional_child("dem", "dem stage options"), in.dem, in.dsm);
    std::optional<fs::path> truth;
    if (auto c = root.optional_child("compare", "compare stage options")) {
        if (c->optional("truth"))
            truth = c->path("truth", "truth DEM GeoTIFF (default: the scene's DEM)");
        if (c->optional("density_pts_m2"))
            in.density_pts_m2 =
                c->number("density_pts_m2", std::nullopt, Range::closed(0, 1e6),
                          "point density for the quality level (default: measured)");
        in.figures = products::parse_figure_formats(
            c->string("figures", "",
                      "figure formats besides PNG, comma-separated: svg, pdf (for papers)"),
            file.string(), c->path_of("figures"));
    }
    in.pipeline_doc->finish();

    in.sim = sim::read_sim_config(in.scene_doc->root());
    in.scene_doc->finish();
    in.detector = detect::read_detector(in.detector_doc->root());
    in.detector_doc->finish();
    if (in.points.first_photon_correction &&
        !std::holds_alternative<detect::GeigerConfig>(in.detector))
        throw ConfigError(file.string(), "points.first_photon_correction", "true",
                          std::string("is for Geiger-mode detectors; the detector is ") +
                              detect::mode_name(in.detector));
    if (!truth) truth = scene_truth_dem(in.sim);
    if (truth) {
        if (!fs::is_regular_file(*truth, ec))
            throw ConfigError(file.string(), "compare.truth", truth->string(), "no such file");
        // Unreadable, or without a CRS to align it with the DEM the run makes (which always has
        // one), it would fail the compare stage after every stage before it has run.
        if (products::probe_raster(truth->string()).crs.empty())
            throw ConfigError(file.string(), "compare.truth", truth->string(),
                              "has no CRS, so it cannot be aligned with the run's DEM (assign "
                              "one, e.g. gdal_edit.py -a_srs EPSG:32617)");
        in.truth = *truth;
    }

    // Files the configs read, fingerprinted.
    std::vector<InputFile> scene_files, truth_files;
    for (const auto& f : in.scene_doc->paths_read())
        if (fs::is_regular_file(f, ec))
            scene_files.push_back({"scene:" + f.string(), f, sha256_file(f)});
    if (in.truth) truth_files.push_back({"truth", *in.truth, sha256_file(*in.truth)});
    in.files.insert(in.files.end(), scene_files.begin(), scene_files.end());
    in.files.insert(in.files.end(), truth_files.begin(), truth_files.end());

    auto key_of = [&](StageId s, const std::string& config, const std::vector<InputFile>& files,
                      const std::string& previous) {
        Sha256 h;
        h.field(binary_fingerprint()).field(stage_name(s)).field(config).field(previous);
        return hash_files(h, files);
    };
    json points_cfg = root.has("points") ? json::parse(root.raw("points")) : json::object();
    json dem_cfg = root.has("dem") ? json::parse(root.raw("dem")) : json::object();
    json compare_cfg = {{"truth", in.truth ? in.truth->string() : ""},
                        {"density_pts_m2", in.density_pts_m2 ? json(*in.density_pts_m2) : json()},
                        {"figures", products::figure_formats_text(in.figures)}};
    in.keys[0] = key_of(StageId::kSimulate, in.scene_doc->dump(), scene_files, "");
    in.keys[1] = key_of(StageId::kDetect, in.detector_doc->dump(), {}, in.keys[0]);
    in.keys[2] = key_of(StageId::kPoints, points_cfg.dump(), {}, in.keys[1]);
    in.keys[3] = key_of(StageId::kDem, dem_cfg.dump(), {}, in.keys[2]);
    in.keys[4] = key_of(StageId::kCompare, compare_cfg.dump(), truth_files, in.keys[3]);
    in.resolved = {{"scene", json::parse(in.scene_doc->dump())},
                   {"detector", json::parse(in.detector_doc->dump())},
                   {"points", points_cfg},
                   {"dem", dem_cfg},
                   {"compare", compare_cfg}};
    return p;
}

std::string Pipeline::describe_json() const {
    const PipelineInputs& in = *in_;
    json j;
    j["pipeline"] = in.file.string();
    j["seeds"] = {{"simulation", in.sim.simulation.seed},
                  {"detector", std::visit([](const auto& d) { return d.seed; }, in.detector)}};
    j["resolved_config"] = in.resolved;
    json files = json::array();
    for (const auto& f : in.files)
        files.push_back({{"role", f.role}, {"path", f.path.string()}, {"sha256", f.sha256}});
    j["inputs"] = files;
    return j.dump();
}

namespace {

// A cache entry is trusted only if every file has the content (SHA-256) it was published with;
// one that does not (or that predates the hashes) is not returned, and `damaged` says it should
// be replaced. The hashes checked go to `content`.
std::optional<json> verified_cache_entry(const fs::path& entry,
                                         const std::vector<std::string>& outputs,
                                         std::map<std::string, std::string>& content,
                                         bool& damaged) {
    std::optional<json> cached = read_json_file(entry / "entry.json");
    if (!cached) return cached;
    const json& sha = cached->contains("sha256") ? (*cached)["sha256"] : json();
    bool ok = sha.is_object() && !sha.empty();
    for (const auto& o : outputs) {
        if (!ok) break;
        std::string got;
        try {
            got = sha256_file(entry / o);
        } catch (const Error&) {
        }
        ok = sha.contains(o) && sha[o].is_string() && sha[o].get<std::string>() == got;
        content[o] = got;
        if (!ok)
            log::warn("run",
                      "cache entry {}: {} is not what was published (SHA-256 differs): "
                      "recomputing and replacing the entry",
                      entry.string(), o);
    }
    if (ok) return cached;
    damaged = true;
    return std::nullopt;
}

// Publishes a computed stage's outputs into the cache: a temporary directory renamed into
// place, so an entry is either complete or absent. Published files are made read-only: they
// are hard links shared with run directories, and an edit in one place must not change the
// others. An existing entry is left (another run published the same bytes) unless it is to be
// replaced (--force, or a damaged entry).
void publish_to_cache(const fs::path& entry, const fs::path& dir, const StageRecord& rec,
                      const std::map<std::string, std::string>& content, bool replace) {
    std::error_code ec;
    const fs::path tmp = entry.string() + fmt::format(".tmp{}", ::getpid());
    fs::remove_all(tmp, ec);
    json bytes = json::object(), sha = json::object();
    for (const auto& o : rec.outputs) {
        link_or_copy(dir / o, tmp / o);
        fs::permissions(tmp / o,
                        fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read, ec);
        bytes[o] = fs::file_size(tmp / o, ec);
        sha[o] = content.at(o);
    }
    write_text_atomic(tmp / "entry.json", json{{"key", rec.key},
                                               {"wall_s", rec.wall_s},
                                               {"peak_memory_mib", rec.peak_memory_mib},
                                               {"throughput", rec.throughput},
                                               {"bytes", bytes},
                                               {"sha256", sha}}
                                              .dump(2));
    fs::create_directories(entry.parent_path(), ec);
    fs::rename(tmp, entry, ec);
    if (!ec) return;
    if (replace) {
        const fs::path old_entry = entry.string() + fmt::format(".old{}", ::getpid());
        std::error_code e2;
        fs::rename(entry, old_entry, e2);
        fs::rename(tmp, entry, e2);
        fs::remove_all(old_entry, e2);
    }
    fs::remove_all(tmp, ec);
}

// Timing and throughput of a stage done earlier (a manifest or cache entry).
void take_recorded(StageRecord& rec, const json& entry) {
    rec.wall_s = entry.value("wall_s", 0.0);
    rec.peak_memory_mib = entry.value("peak_memory_mib", 0.0);
    rec.throughput = entry.value("throughput", "");
}

// What the run records after a stage beyond its outputs: the detections' figures, the density
// and error budget after dem, the report after compare.
void after_stage(StageId s, const PipelineInputs& in, const fs::path& dir, json& m,
                 Manifest& manifest, RunSummary& summary) {
    if (s == StageId::kDetect) record_detections(dir / "detections.h5", m);
    if (s == StageId::kDem) {
        summary.density_pts_m2 = measured_density(dir / "points.las", dir / "dem.tif");
        m["density_pts_m2"] = summary.density_pts_m2;
        manifest.write();  // the dem entry first: a failing budget must not cost the stage
        try {
            summary.budget = compute_error_budget(
                dir / "cube.h5", dir / "dem.tif", in.sim, in.detector, in.dem, in.truth,
                detect::read_calibration(h5::File::open(dir / "detections.h5")),
                in.points.first_photon_correction);
            m["error_budget"] = json::parse(summary.budget->to_json());
        } catch (const std::exception& e) {
            log::warn("run", "error budget not computed: {}", e.what());
            m["error_budget"] = nullptr;
        }
    }
    if (s == StageId::kCompare) summary.report_json = read_text(dir / "report" / "report.json");
}

// One pass of run_pipeline: what each stage reads, and whether a stage before it was
// recomputed (which invalidates the manifest entries after it).
struct RunContext {
    const PipelineInputs& in;
    const RunOptions& opt;
    const fs::path& dir;
    Manifest& manifest;
    RunSummary& summary;
    bool upstream_ran = false;
};

// The manifest entry of a stage, its figures after it, and the record in the summary.
void record_stage(RunContext& c, const StageRecord& rec, const json& outputs) {
    json& m = c.manifest.doc;
    m["stages"][stage_name(rec.stage)] = {{"key", rec.key},
                                          {"status", rec.status},
                                          {"wall_s", rec.wall_s},
                                          {"peak_memory_mib", rec.peak_memory_mib},
                                          {"throughput", rec.throughput},
                                          {"outputs", outputs}};
    after_stage(rec.stage, c.in, c.dir, m, c.manifest, c.summary);
    c.manifest.write();
    c.summary.stages.push_back(rec);
}

// Compare without a truth DEM: nothing to score against.
void skip_stage(RunContext& c, StageRecord rec) {
    rec.status = "skipped";
    log::warn("run",
              "compare skipped: no truth DEM (set compare.truth, or use a scene with one DEM)");
    remove_outputs(c.dir, all_stage_outputs(rec.stage));
    c.manifest.doc["stages"][stage_name(rec.stage)] = {
        {"key", rec.key}, {"status", "skipped"}, {"outputs", json::object()}};
    c.summary.stages.push_back(rec);
}

// Computes a stage: this stage's and every later one's outputs are removed first.
void compute_stage(RunContext& c, StageRecord& rec) {
    const int i = int(rec.stage);
    for (int j = i; j < kStageCount; ++j) {
        remove_outputs(c.dir, all_stage_outputs(StageId(j)));
        c.manifest.doc["stages"].erase(stage_name(StageId(j)));
    }
    c.manifest.write();
    log::info("run", "[{}/{}] {}", i + 1, kStageCount, stage_name(rec.stage));
    reset_peak_rss();
    const auto t0 = std::chrono::steady_clock::now();
    const StageResult r = run_stage(rec.stage, c.in, c.opt, c.dir, c.summary);
    rec.status = "computed";
    rec.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rec.peak_memory_mib = peak_rss_mib();
    rec.throughput = r.throughput;
    c.upstream_ran = true;
}

// Brings a stage up to date: re-used where the manifest's entry has its key and unchanged
// outputs, linked from the cache where an entry there verifies, computed (and published to
// the cache) otherwise; then recorded.
void bring_up_to_date(RunContext& c, StageRecord rec) {
    const RunOptions& opt = c.opt;
    const fs::path cache_entry =
        opt.cache_dir ? *opt.cache_dir / stage_name(rec.stage) / rec.key : fs::path();
    const std::optional<json> old = (opt.force || c.upstream_ran)
                                        ? std::nullopt
                                        : c.manifest.reusable(rec.stage, rec.key, c.dir);
    std::map<std::string, std::string> content;  // SHA-256 of each output, once known
    bool damaged_entry = false;
    const std::optional<json> cached =
        !old && !opt.force && opt.cache_dir
            ? verified_cache_entry(cache_entry, rec.outputs, content, damaged_entry)
            : std::nullopt;
    if (old) {
        rec.status = "reused";
        take_recorded(rec, *old);
    } else if (cached) {
        remove_outputs(c.dir, all_stage_outputs(rec.stage));
        for (const auto& o : rec.outputs) link_or_copy(cache_entry / o, c.dir / o);
        rec.status = "cached";
        take_recorded(rec, *cached);
    } else {
        compute_stage(c, rec);
        for (const auto& o : rec.outputs) content[o] = sha256_file(c.dir / o);
        if (opt.cache_dir)
            publish_to_cache(cache_entry, c.dir, rec, content, opt.force || damaged_entry);
    }
    if (rec.status != "computed")
        log::info("run", "[{}/{}] {}: {} (key {})", int(rec.stage) + 1, kStageCount,
                  stage_name(rec.stage),
                  rec.status == "reused" ? "up to date, re-used" : "linked from the cache",
                  rec.key.substr(0, 12));
    // A re-used stage's stamps were just verified; the others are taken now, with the hashes
    // already computed (a cube may be gigabytes).
    json outputs = json::object();
    if (old && old->contains("outputs"))
        outputs = (*old)["outputs"];
    else
        for (const auto& o : rec.outputs) outputs[o] = file_stamp(c.dir / o, content[o]);
    record_stage(c, rec, outputs);
}

}  // namespace

ConfigKind config_kind_of(const fs::path& file) {
    ConfigDocument doc = ConfigDocument::load(file);
    ConfigReader root = doc.root();
    if (root.has("pipeline")) return ConfigKind::kStudy;
    if (root.has("detector") || (root.has("scene") && root.raw("scene").front() == '"'))
        return ConfigKind::kPipeline;
    if (root.has("mode")) return ConfigKind::kDetector;
    return ConfigKind::kScene;
}

RunSummary run_pipeline(const Pipeline& p, const RunOptions& opt) {
    const PipelineInputs& in = p.inputs();
    const fs::path& dir = opt.output_dir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir.string(), "cannot create the output directory: " + ec.message());
    const DirLock lock(dir);
    Manifest manifest(dir);
    json& m = manifest.doc;
    m["photongate_version"] = software_version();
    m["binary_sha256"] = binary_fingerprint();
    m["command_line"] = opt.command_line;
    const json described = json::parse(p.describe_json());
    for (const auto& [k, v] : described.items()) m[k] = v;
    m["threads"] = opt.threads;
    // Until every stage is done the manifest says complete: false (written before any output
    // is touched); entries of stages not yet reached stay as they were (their keys decide).
    m["stages"] = manifest.old_stages();
    m["complete"] = false;
    manifest.write();

    RunSummary summary;
    RunContext c{in, opt, dir, manifest, summary};
    for (int i = 0; i < kStageCount; ++i) {
        const StageId s = StageId(i);
        StageRecord rec{s, in.keys[size_t(i)], "", 0.0, 0.0, "", stage_outputs(s, in)};
        if (s == StageId::kCompare && !in.truth)
            skip_stage(c, std::move(rec));
        else
            bring_up_to_date(c, std::move(rec));
    }
    m["complete"] = true;
    manifest.write();
    write_run_page(dir);
    return summary;
}

// The "points" section of a pipeline file, or of photongate survey's --points file.
void read_dem_section(std::optional<ConfigReader> r, products::DemOptions& o, bool& dsm) {
    dsm = false;
    if (!r) return;
    o.resolution =
        r->meters("resolution_m", 1.0, Range::open_closed(0, 1e5), "DEM cell size, CRS units")
            .value();
    o.method = r->enumeration("method", std::optional(products::DemMethod::kTin),
                              products::kDemMethodNames, "gridding method");
    o.all_points = r->boolean("all_points", false, "grid every point, not only class 2");
    o.max_fill_cells = int(r->integer("fill_cells", 0, Range::closed(0, 10000),
                                      "fill nodata gaps up to this many cells wide"));
    dsm = r->boolean("dsm", false, "also write dsm.tif from first returns");
}

products::PointsOptions read_points_section(std::optional<ConfigReader> r) {
    products::PointsOptions o;
    if (!r) return o;
    o.crs = r->string(
        "crs", "",
        "output CRS (EPSG:xxxx, WKT, PROJ); default the scene DEM's CRS, else UTM of the origin");
    const std::string version =
        r->choice("las_version", "1.4", {"1.4", "1.2"}, "LAS version written");
    o.las_minor = version == "1.4" ? 4 : 2;
    const int64_t fmt_default = o.las_minor == 4 ? 6 : 1;
    o.point_format = int(r->integer("point_format", fmt_default, Range::closed(0, 10),
                                    "LAS point format: 6, 7 or 8 for LAS 1.4; 1 or 3 for LAS 1.2"));
    const bool ok = o.las_minor == 4 ? (o.point_format >= 6 && o.point_format <= 8)
                                     : (o.point_format == 1 || o.point_format == 3);
    if (!ok)
        r->fail("point_format", o.las_minor == 4 ? "LAS 1.4 output takes formats 6, 7 or 8"
                                                 : "LAS 1.2 output takes formats 1 or 3");
    o.signal_only =
        r->boolean("signal_only", false, "keep only detections whose truth label is signal");
    o.first_photon_correction = r->boolean("first_photon_correction", false,
                                           "Geiger mode: correct first fires for the first-photon "
                                           "bias from each pixel's fire statistics");
    const bool window_given =
        r->has("first_photon_window_pulses");  // before reading records the default
    o.first_photon_window_pulses = uint32_t(r->integer(
        "first_photon_window_pulses", int64_t(o.first_photon_window_pulses),
        Range::closed(1, products::kMaxFirstPhotonWindowPulses),
        "consecutive pulses per pixel statistics window of the first-photon correction"));
    if (!o.first_photon_correction && window_given)
        r->fail("first_photon_window_pulses", "is used only with first_photon_correction: true");
    if (auto d = r->optional_child(
            "denoise",
            "density noise filter (class 7): {\"auto\": true} or radius_m + min_neighbors")) {
        o.denoise_auto = d->boolean(
            "auto", false,
            "derive radius and neighbour count from the detector's noise rate (Geiger mode)");
        if (o.denoise_auto) {
            if (d->has("radius_m"))
                d->fail("radius_m", "is not used with \"auto\": true (the radius is derived)");
            d->declare_consumed("radius_m");
            d->declare_consumed("min_neighbors");
            o.denoise_target_survival =
                d->number("target_survival", 0.01, Range::open_closed(0, 0.5),
                          "noise survival the neighbour count is chosen for");
            o.denoise_signal_keep = d->number("signal_keep", 0.99, Range::open(0, 1),
                                              "predicted surface-point keep the radius must reach");
            if (o.signal_only) r->fail("signal_only", "cannot be combined with denoise.auto");
        } else {
            d->declare_consumed("target_survival");
            d->declare_consumed("signal_keep");
            o.denoise_radius = d->meters("radius_m", std::nullopt, Range::open_closed(0, 1e4),
                                         "neighbour search radius, CRS units")
                                   .value();
            o.denoise_min_neighbors =
                int(d->integer("min_neighbors", 2, Range::closed(1, 1000),
                               "neighbours within the radius a point needs to be kept"));
        }
    }
    if (auto g = r->optional_child(
            "ground",
            "ground classification (class 2), approximate progressive morphological filter")) {
        products::GroundParams p;
        p.cell_size = g->meters("cell_m", 1.0, Range::open_closed(0, 1e4),
                                "grid cell of the morphological opening, CRS units")
                          .value();
        p.max_window_size = g->meters("max_window_m", 20.0, Range::open_closed(0, 1e4),
                                      "largest object removed, CRS units")
                                .value();
        p.slope = g->number("slope", 1.0, Range::open_closed(0, 100),
                            "terrain slope tolerated (rise/run)");
        p.initial_distance = g->meters("initial_distance_m", 0.5, Range::open_closed(0, 1e4),
                                       "height above the opened surface still ground")
                                 .value();
        p.max_distance =
            g->meters("max_distance_m", 3.0, Range::open_closed(0, 1e4), "largest such height")
                .value();
        p.exact = g->boolean("exact", false, "PCL's exact filter (slow; a reference)");
        o.ground = p;
    }
    const double thin = r->meters("thin_voxel_m", 0.0, Range::closed(0, 1e4),
                                  "voxel thinning cube side, CRS units (0 = off)")
                            .value();
    if (thin > 0) o.thin_voxel = thin;
    return o;
}

}  // namespace photongate::app
