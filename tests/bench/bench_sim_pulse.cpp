// End-to-end simulator benchmark (STYLE §13). Per scene and thread count it measures
//   - a full pulse (Simulator::simulate_pulse): photons/s, pulses/s and the cost per pulse split
//     into shooting, photon-map build, gathering and binning;
//   - raw Embree throughput for the SAME rays on the SAME scene: the primary photon rays of the
//     pulse (regenerated like sim/photon/scatter.cpp does for bounce 0) and the pixel sample rays
//     (like sim/capture/capture.cpp), through EmbreeScene::intersect_raw_count (no refinement,
//     no output) and EmbreeScene::intersect (double refinement, Hit output);
//   - gathers/s: pixel samples/s and photon contributions/s of the capture phase.
// The ratio simulator photons/s ÷ raw Embree rays/s says how close the simulator is to the
// ray-tracing limit. The scenes pin the pure photon-map estimator (the default direct + indirect
// one shoots no photon on the plane): this benchmark measures the photon pass; the direct
// estimator's cost against its error is tests/bench/error_vs_time.py's and gmapd_survey.py's.
// Scenes: the flat plane of examples/flat_plane, and a synthetic hilly DEM
// (1000×1000 cells of 1 m, z = 20·sin(x/50)·cos(y/70), EPSG:32617) written to a temp dir at
// start-up, both loaded whole (~2 M triangles, "dem") and through the simulator's default view
// window ("dem_window"). Platform static at 1000 m, 32×32 focal plane, 200k photons/pulse,
// seed 1, always pulse 0. Each benchmark is warmed up, then repeated and the median reported.
//
// Usage: bench_sim_pulse [--reps=N] [--scenes=plane,dem,dem_window] [--threads=1,2]
//                        [--json=FILE] [Google Benchmark flags, e.g. --benchmark_filter=pulse]
// JSON lines (one per measurement) go to stdout after the table, and are appended to FILE
// (--json or the PHOTONGATE_BENCH_JSON environment variable) when given.
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/combinable.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "sim/capture/focal_plane.h"
#include "sim/core/config.h"
#include "sim/core/frames.h"
#include "sim/core/rng.h"
#include "sim/photon/emitter.h"
#include "sim/platform/platform.h"
#include "sim/sim_config.h"
#include "sim/sim_stage.h"
#include "sim/trace/embree_scene.h"

#ifndef PHOTONGATE_SOURCE_DIR
#define PHOTONGATE_SOURCE_DIR "."
#endif
#ifndef PHOTONGATE_GIT_COMMIT
#define PHOTONGATE_GIT_COMMIT "unknown"
#endif

namespace fs = std::filesystem;
using namespace photongate;
using namespace photongate::sim;

namespace {

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t0) {
    return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// Same work-unit sizes as sim/sim_stage.cpp (kPhotonBatch, kPixelChunk × samples per pixel).
constexpr size_t kPhotonBatch = 4096;
constexpr uint32_t kPixelChunk = 16;

constexpr double kDemOriginLatDeg = 43.0, kDemOriginLonDeg = -81.0;  // UTM 17N central meridian
constexpr int kDemCells = 1000;                                      // 1000 × 1000 cells of 1 m

// ---------------------------------------------------------------------------------------------
// Environment: CPU model, commit.

std::string cpu_model() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) {
            const auto colon = line.find(':');
            if (colon != std::string::npos) {
                std::string m = line.substr(colon + 1);
                m.erase(0, m.find_first_not_of(" \t"));
                return m;
            }
        }
    return "unknown";
}

std::string run_command(const std::string& cmd) {
    std::string out;
    if (FILE* p = popen(cmd.c_str(), "r")) {
        char buf[256];
        while (fgets(buf, sizeof buf, p)) out += buf;
        pclose(p);
    }
    while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
    return out;
}

// The source tree's HEAD now (the compile-time value if git is unavailable), "-dirty" when the
// work tree differs from it.
std::string git_commit() {
    const std::string dir = PHOTONGATE_SOURCE_DIR;
    std::string c = run_command("git -C '" + dir + "' rev-parse --short HEAD 2>/dev/null");
    if (c.empty()) return PHOTONGATE_GIT_COMMIT;
    if (!run_command("git -C '" + dir + "' status --porcelain --untracked-files=no 2>/dev/null")
             .empty())
        c += "-dirty";
    return c;
}

// ---------------------------------------------------------------------------------------------
// Scenes.

const char* kInstrumentJson = R"(
  "instrument": {
    "source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian",
               "pulse_fwhm_ns": 1.0, "beam_profile": "gaussian", "divergence_mrad": 0.5,
               "prf_hz": 20000, "position_instr_m": [0, 0, 0]},
    "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                 "position_instr_m": [0, 0, 0],
                 "focal_plane": {"rows": 32, "cols": 32, "ifov_urad": 50}},
    "gate": {"start_ns": 6600, "stop_ns": 6750, "delta_ns": 0.1}
  },
  "platform": {"static": {"position_enu_m": [0, 0, 1000],
                          "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}},
  "tasks": [{"start_s": 0.0, "pulses": 1}],
)";

std::string plane_json() {
    return std::string(R"({
  "scene": {
    "origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
    "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1],
                  "half_size_m": 200, "material": "soil"}],
    "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}},
    "atmosphere": {"extinction_per_m": 0.0, "backscatter_per_m_sr": 0.0}
  },)") + kInstrumentJson +
           R"(
  "simulation": {"photons_per_pulse": 200000, "seed": 1, "estimator": "photon_map"}
})";
}

// view_margin_m: 2000 loads the whole raster; 50 (the default) reads only the view window.
std::string dem_json(const fs::path& tif, double view_margin_m) {
    return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": {}, "lon_deg": {}, "h_m": 0.0}},
    "geometry": [{{"type": "dem", "path": "{}", "material": "soil"}}],
    "materials": {{"soil": {{"brdf": "lambertian", "reflectance": 0.3}}}},
    "atmosphere": {{"extinction_per_m": 0.0, "backscatter_per_m_sr": 0.0}}
  }},{}
  "simulation": {{"photons_per_pulse": 200000, "seed": 1, "estimator": "photon_map", "view_margin_m": {}}}
}})",
                       kDemOriginLatDeg, kDemOriginLonDeg, tif.string(), kInstrumentJson,
                       view_margin_m);
}

// Writes the hilly DEM: a UTM 17N raster of 1 m cells centred on the (rounded) UTM coordinates
// of the scene origin; x, y are metres from that centre.
void write_hills_dem(const fs::path& path) {
    GDALAllRegister();
    OGRSpatialReference wgs84, utm;
    wgs84.SetFromUserInput("EPSG:4326");
    utm.SetFromUserInput("EPSG:32617");
    wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRCoordinateTransformation* ct = OGRCreateCoordinateTransformation(&wgs84, &utm);
    if (!ct)
        throw std::runtime_error(
            "OGRCreateCoordinateTransformation EPSG:4326 -> EPSG:32617 failed");
    double e = kDemOriginLonDeg, n = kDemOriginLatDeg;
    const bool ok = ct->Transform(1, &e, &n);
    OGRCoordinateTransformation::DestroyCT(ct);
    if (!ok) throw std::runtime_error("origin transform to UTM failed");
    const double e0 = std::round(e), n0 = std::round(n);

    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
    if (!drv) throw std::runtime_error("GDAL GTiff driver missing");
    GDALDataset* ds =
        drv->Create(path.string().c_str(), kDemCells, kDemCells, 1, GDT_Float32, nullptr);
    if (!ds) throw std::runtime_error("cannot create " + path.string());
    double gt[6] = {e0 - kDemCells / 2.0, 1.0, 0.0, n0 + kDemCells / 2.0, 0.0, -1.0};
    ds->SetGeoTransform(gt);
    ds->SetSpatialRef(&utm);
    std::vector<float> z(size_t(kDemCells) * kDemCells);
    for (int row = 0; row < kDemCells; ++row)
        for (int col = 0; col < kDemCells; ++col) {
            const double x = col + 0.5 - kDemCells / 2.0, y = kDemCells / 2.0 - (row + 0.5);
            z[size_t(row) * kDemCells + col] =
                float(20.0 * std::sin(x / 50.0) * std::cos(y / 70.0));
        }
    const CPLErr err =
        ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, kDemCells, kDemCells, z.data(), kDemCells,
                                       kDemCells, GDT_Float32, 0, 0, nullptr);
    GDALClose(ds);
    if (err != CE_None) throw std::runtime_error("writing " + path.string() + " failed");
}

struct BenchScene {
    std::string name;
    std::unique_ptr<SimConfig> cfg;  // must outlive sim
    std::unique_ptr<Simulator> sim;
    std::unique_ptr<EmbreeScene> raw;  // a second BVH over sim->scene(), for the raw measurements
    std::vector<Ray> photon_rays, pixel_rays;
    size_t pixel_chunk_rays = 0;
    double setup_s = 0;
    PulseWorkspacePtr ws;
};

// The primary photon rays of pulse 0, exactly as trace_photon_batch launches them.
std::vector<Ray> primary_photon_rays(const SimConfig& c, uint64_t pulse, double t_s) {
    const auto& src = c.instrument.source;
    const PlatformState st = platform_state(c.platform, t_s);
    const RigidTransform enu_from_src =
        st.enu_from_instr * RigidTransform{src.q_instr_from_src, src.position_instr};
    const Emitter emitter(src, enu_from_src.translation, enu_from_src.rotation);
    std::vector<Ray> rays;
    rays.reserve(c.simulation.photons_per_pulse);
    for (uint64_t i = 0; i < c.simulation.photons_per_pulse; ++i) {
        Rng launch(c.simulation.seed, pulse, RngStream::kEmitter, i);
        glm::dvec3 o, d;
        emitter.launch(launch, o, d);
        rays.push_back({o, d, 1e30});
    }
    return rays;
}

// The pixel sample rays of pulse 0 in pixel order, exactly as capture_pixels builds them.
std::vector<Ray> pixel_sample_rays(const SimConfig& c, uint64_t pulse, double t_s) {
    const auto& rx = c.instrument.receiver;
    const PlatformState st = platform_state(c.platform, t_s);
    const RigidTransform enu_from_rx =
        st.enu_from_instr * RigidTransform{rx.q_instr_from_rx, rx.position_instr};
    const FocalPlane& fp = rx.focal_plane;
    const uint32_t n = c.simulation.samples_per_pixel_side;
    std::vector<Ray> rays;
    for (uint32_t pix = 0; pix < fp.pixels(); ++pix) {
        const uint32_t row = pix / fp.cols, col = pix % fp.cols;
        Rng rng(c.simulation.seed, pulse, RngStream::kPixelJitter, pix);
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = 0; j < n; ++j) {
                const double ju = c.simulation.jitter_samples ? rng.uniform() : 0.5;
                const double jv = c.simulation.jitter_samples ? rng.uniform() : 0.5;
                const double u = fp.u_of(row + (i + ju) / n), v = fp.v_of(col + (j + jv) / n);
                const double q = 1.0 + u * u + v * v;
                rays.push_back({enu_from_rx.translation,
                                enu_from_rx.apply_dir(glm::dvec3(u, v, 1.0) / std::sqrt(q)), 1e30});
            }
    }
    return rays;
}

std::unique_ptr<BenchScene> make_scene(const std::string& name, const std::string& json) {
    const auto t0 = clock_type::now();
    auto s = std::make_unique<BenchScene>();
    s->name = name;
    ConfigDocument doc =
        ConfigDocument::from_text(json, "bench:" + name, fs::temp_directory_path());
    s->cfg = std::make_unique<SimConfig>(read_sim_config(doc.root()));
    doc.finish();
    s->sim = std::make_unique<Simulator>(*s->cfg);
    s->ws = s->sim->make_workspace();
    s->raw = std::make_unique<EmbreeScene>(s->sim->scene());
    s->photon_rays = primary_photon_rays(*s->cfg, 0, s->cfg->tasks[0].start_s);
    s->pixel_rays = pixel_sample_rays(*s->cfg, 0, s->cfg->tasks[0].start_s);
    const uint32_t n = s->cfg->simulation.samples_per_pixel_side;
    s->pixel_chunk_rays = size_t(kPixelChunk) * n * n;
    s->setup_s = seconds_since(t0);
    return s;
}

// ---------------------------------------------------------------------------------------------
// Benchmarks.

struct Meta {
    std::string name, kind, scene;
    int threads = 1;
};
std::vector<Meta> g_meta;

void bench_pulse(benchmark::State& state, BenchScene* s, int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    PulseWorkspace* ws = s->ws.get();
    PulseOutput out;
    const double t_s = s->cfg->tasks[0].start_s;
    s->sim->simulate_pulse(0, 0, t_s, *ws, out);  // warm-up: workspace capacity, thread-locals
    double wall = 0, shoot = 0, build = 0, gather_ts = 0, binning_ts = 0;
    uint64_t pulses = 0, photons = 0, rays = 0, stored = 0, samples = 0, contributions = 0;
    for (auto _ : state) {
        const auto t0 = clock_type::now();
        s->sim->simulate_pulse(0, 0, t_s, *ws, out);
        const double dt = seconds_since(t0);
        state.SetIterationTime(dt);
        wall += dt, shoot += out.shoot_s, build += out.build_s;
        gather_ts += out.capture.gather_s, binning_ts += out.capture.binning_s;
        ++pulses, photons += out.forward.launched, rays += out.forward.rays,
            stored += out.forward.stored;
        samples += out.capture.samples, contributions += out.capture.photon_contributions;
    }
    const double p = double(pulses);
    const double capture = wall - shoot - build;  // wall time of the backward pass
    // gather_s and binning_s are summed over pixel chunks (thread-seconds); split the capture
    // wall time in their proportion.
    const double gather_frac =
        gather_ts + binning_ts > 0 ? gather_ts / (gather_ts + binning_ts) : 1.0;
    auto& c = state.counters;
    c["photons_per_s"] = photons / wall;
    c["pulses_per_s"] = p / wall;
    c["pulse_ms"] = 1e3 * wall / p;
    c["shoot_ms"] = 1e3 * shoot / p;
    c["build_ms"] = 1e3 * build / p;
    c["capture_ms"] = 1e3 * capture / p;
    c["gather_ms"] = 1e3 * capture * gather_frac / p;
    c["binning_ms"] = 1e3 * capture * (1 - gather_frac) / p;
    c["gather_thread_ms"] = 1e3 * gather_ts / p;
    c["binning_thread_ms"] = 1e3 * binning_ts / p;
    c["shoot_photons_per_s"] = photons / shoot;
    c["forward_rays_per_s"] = rays / shoot;
    c["rays_per_photon"] = double(rays) / photons;
    c["stored_per_pulse"] = stored / p;
    c["samples_per_pulse"] = samples / p;
    c["contributions_per_pulse"] = contributions / p;
    c["gathers_per_s"] = samples / capture;
    c["contributions_per_s"] = contributions / capture;
}

enum class RayKind { kRawIncoherent, kRawCoherent, kRefined };

void bench_rays(benchmark::State& state, BenchScene* s, int threads, const std::vector<Ray>* rays,
                size_t chunk, RayKind kind, bool coherent) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    const size_t n_chunks = (rays->size() + chunk - 1) / chunk;
    const EmbreeScene& tracer = *s->raw;
    auto run = [&]() -> uint64_t {
        tbb::combinable<uint64_t> hits([] { return uint64_t{0}; });
        tbb::parallel_for(
            tbb::blocked_range<size_t>(0, n_chunks, 1),
            [&](const tbb::blocked_range<size_t>& r) {
                thread_local std::vector<Hit> out;
                for (size_t k = r.begin(); k != r.end(); ++k) {
                    const size_t first = k * chunk, count = std::min(chunk, rays->size() - first);
                    const std::span<const Ray> span(rays->data() + first, count);
                    if (kind == RayKind::kRefined) {
                        out.resize(count);
                        tracer.intersect(span, out, coherent);
                        uint64_t h = 0;
                        for (size_t i = 0; i < count; ++i) h += out[i].valid;
                        hits.local() += h;
                    } else {
                        hits.local() += tracer.intersect_raw_count(span, coherent);
                    }
                }
            },
            tbb::simple_partitioner());
        return hits.combine(std::plus<uint64_t>());
    };
    run();  // warm-up
    double wall = 0;
    uint64_t traced = 0, hit = 0;
    for (auto _ : state) {
        const auto t0 = clock_type::now();
        const uint64_t h = run();
        const double dt = seconds_since(t0);
        state.SetIterationTime(dt);
        wall += dt, traced += rays->size(), hit += h;
        benchmark::DoNotOptimize(h);
    }
    state.counters["rays_per_s"] = traced / wall;
    state.counters["hit_fraction"] = double(hit) / traced;
    state.counters["rays_per_batch"] = double(rays->size());
}

// Collects the median of each benchmark's repetitions while printing the usual console output.
class CollectingReporter : public benchmark::ConsoleReporter {
  public:
    std::map<std::string, Run> medians;
    void ReportRuns(const std::vector<Run>& runs) override {
        // With one repetition there are no aggregates: the single run is the median.
        for (const Run& r : runs)
            if ((r.run_type == Run::RT_Aggregate && r.aggregate_name == "median") ||
                (r.run_type == Run::RT_Iteration && r.repetitions <= 1))
                medians.insert_or_assign(r.run_name.function_name, r);
        ConsoleReporter::ReportRuns(runs);
    }
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, sep))
        if (!item.empty()) out.push_back(item);
    return out;
}

double counter(const CollectingReporter& rep, const std::string& name, const std::string& key) {
    const auto it = rep.medians.find(name);
    if (it == rep.medians.end()) return std::nan("");
    const auto c = it->second.counters.find(key);
    return c == it->second.counters.end() ? std::nan("") : double(c->second);
}

std::string bench_name(const std::string& kind, const std::string& scene, int threads) {
    return fmt::format("{}/{}/threads:{}", kind, scene, threads);
}

}  // namespace

int main(int argc, char** argv) {
    int reps = 5;
    std::vector<std::string> scene_names{"plane", "dem", "dem_window"};
    std::vector<int> thread_counts{1, 2};
    std::string json_path =
        std::getenv("PHOTONGATE_BENCH_JSON") ? std::getenv("PHOTONGATE_BENCH_JSON") : "";
    std::vector<char*> gb_args{argv[0]};
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a.rfind("--reps=", 0) == 0)
            reps = std::max(1, std::stoi(a.substr(7)));
        else if (a.rfind("--scenes=", 0) == 0)
            scene_names = split(a.substr(9), ',');
        else if (a.rfind("--threads=", 0) == 0) {
            thread_counts.clear();
            for (const auto& t : split(a.substr(10), ','))
                thread_counts.push_back(std::max(1, std::stoi(t)));
        } else if (a.rfind("--json=", 0) == 0)
            json_path = a.substr(7);
        else
            gb_args.push_back(argv[i]);
    }
    int gb_argc = int(gb_args.size());
    benchmark::Initialize(&gb_argc, gb_args.data());
    if (benchmark::ReportUnrecognizedArguments(gb_argc, gb_args.data())) return 1;

    const std::string cpu = cpu_model(), commit = git_commit();
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    const fs::path tmp = fs::temp_directory_path() / fmt::format("photongate_bench_{}", getpid());
    std::vector<std::unique_ptr<BenchScene>> scenes;
    try {
        fs::create_directories(tmp);
        const fs::path tif = tmp / "hills.tif";
        bool dem_written = false;
        for (const auto& name : scene_names) {
            if ((name == "dem" || name == "dem_window") && !dem_written) {
                const auto t0 = clock_type::now();
                write_hills_dem(tif);
                dem_written = true;
                fmt::print(stderr, "wrote {} ({}x{} cells) in {:.2f} s\n", tif.string(), kDemCells,
                           kDemCells, seconds_since(t0));
            }
            if (name == "plane")
                scenes.push_back(make_scene(name, plane_json()));
            else if (name == "dem")
                scenes.push_back(make_scene(name, dem_json(tif, 2000.0)));
            else if (name == "dem_window")
                scenes.push_back(make_scene(name, dem_json(tif, 50.0)));
            else
                throw std::runtime_error("unknown scene '" + name + "' (plane, dem, dem_window)");
            const BenchScene& s = *scenes.back();
            fmt::print(stderr,
                       "scene {}: {} triangles, {} photon rays, {} pixel sample rays, set up in "
                       "{:.2f} s\n",
                       s.name, s.sim->triangle_count(), s.photon_rays.size(), s.pixel_rays.size(),
                       s.setup_s);
        }
    } catch (const std::exception& e) {
        fmt::print(stderr, "bench_sim_pulse: set-up failed: {}\n", e.what());
        std::error_code ec;
        fs::remove_all(tmp, ec);
        return 1;
    }

    // The simulator traces bounce 0 with the coherent flag (scatter.cpp) and pixel samples with
    // it too; the photon rays are also timed with the incoherent flag, as for scattered photons.
    for (const auto& sp : scenes) {
        BenchScene* s = sp.get();
        for (int t : thread_counts) {
            auto reg = [&](const std::string& kind, auto fn) {
                const std::string name = bench_name(kind, s->name, t);
                g_meta.push_back({name, kind, s->name, t});
                benchmark::RegisterBenchmark(name.c_str(), fn)
                    ->UseManualTime()
                    ->Unit(benchmark::kMillisecond)
                    ->Repetitions(reps)
                    ->ReportAggregatesOnly(true)
                    ->MinWarmUpTime(0.2);
            };
            reg("pulse", [s, t](benchmark::State& st) { bench_pulse(st, s, t); });
            reg("photons_raw_incoherent", [s, t](benchmark::State& st) {
                bench_rays(st, s, t, &s->photon_rays, kPhotonBatch, RayKind::kRawIncoherent, false);
            });
            reg("photons_raw_coherent", [s, t](benchmark::State& st) {
                bench_rays(st, s, t, &s->photon_rays, kPhotonBatch, RayKind::kRawCoherent, true);
            });
            reg("photons_refined", [s, t](benchmark::State& st) {
                bench_rays(st, s, t, &s->photon_rays, kPhotonBatch, RayKind::kRefined, true);
            });
            reg("pixels_raw", [s, t](benchmark::State& st) {
                bench_rays(st, s, t, &s->pixel_rays, s->pixel_chunk_rays, RayKind::kRawCoherent,
                           true);
            });
            reg("pixels_refined", [s, t](benchmark::State& st) {
                bench_rays(st, s, t, &s->pixel_rays, s->pixel_chunk_rays, RayKind::kRefined, true);
            });
        }
    }

    CollectingReporter rep;
    benchmark::RunSpecifiedBenchmarks(&rep);
    benchmark::Shutdown();

    // ---- Table.
    auto num = [](double v, const char* f) {
        return std::isnan(v) ? std::string("-") : fmt::format(fmt::runtime(f), v);
    };
    fmt::print(
        "\nphotongate bench_sim_pulse: commit {}, CPU {} ({} online), median of {} repetitions\n",
        commit, cpu, ncpu, reps);
    for (const auto& sp : scenes) {
        const BenchScene& s = *sp;
        fmt::print("\nscene {} ({} triangles, {} photons/pulse, {} pixel samples/pulse)\n", s.name,
                   s.sim->triangle_count(), s.photon_rays.size(), s.pixel_rays.size());
        fmt::print(
            "{:>3} {:>9} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>6} | {:>8} {:>8} {:>8} {:>6} {:>6} "
            "| {:>7} "
            "{:>7} {:>6} | {:>8} {:>9}\n",
            "thr", "Mphot/s", "pulse/s", "pul ms", "shoot", "build", "gather", "binning", "ray/ph",
            "raw inc", "raw coh", "refined", "r/inc", "r/coh", "px raw", "px ref", "px r/r",
            "gath k/s", "contrib M/s");
        for (int t : thread_counts) {
            auto pc = [&](const char* k) {
                return counter(rep, bench_name("pulse", s.name, t), k);
            };
            auto rr = [&](const char* kind) {
                return counter(rep, bench_name(kind, s.name, t), "rays_per_s");
            };
            const double ph = pc("photons_per_s");
            const double inc = rr("photons_raw_incoherent"), coh = rr("photons_raw_coherent"),
                         ref = rr("photons_refined");
            const double pxr = rr("pixels_raw"), pxf = rr("pixels_refined");
            fmt::print(
                "{:>3} {:>9} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>6} | {:>8} {:>8} {:>8} {:>6} "
                "{:>6} | "
                "{:>7} {:>7} {:>6} | {:>8} {:>9}\n",
                t, num(ph / 1e6, "{:.3f}"), num(pc("pulses_per_s"), "{:.1f}"),
                num(pc("pulse_ms"), "{:.2f}"), num(pc("shoot_ms"), "{:.2f}"),
                num(pc("build_ms"), "{:.2f}"), num(pc("gather_ms"), "{:.2f}"),
                num(pc("binning_ms"), "{:.2f}"), num(pc("rays_per_photon"), "{:.3f}"),
                num(inc / 1e6, "{:.2f}"), num(coh / 1e6, "{:.2f}"), num(ref / 1e6, "{:.2f}"),
                num(ph / inc, "{:.3f}"), num(ph / coh, "{:.3f}"), num(pxr / 1e6, "{:.2f}"),
                num(pxf / 1e6, "{:.2f}"), num(pxf / pxr, "{:.2f}"),
                num(pc("gathers_per_s") / 1e3, "{:.1f}"),
                num(pc("contributions_per_s") / 1e6, "{:.2f}"));
        }
    }
    fmt::print(
        "\nMphot/s: simulated photons per second of pulse wall time; shoot/build/gather/binning: "
        "ms per pulse\n"
        "(gather includes tracing the pixel samples; gather+binning wall split in proportion to "
        "their\n"
        "thread-seconds); raw inc/coh: intersect_raw_count on the pulse's primary photon rays "
        "(Mrays/s),\n"
        "refined: intersect with double refinement; r/inc, r/coh: simulator photons/s ÷ raw "
        "rays/s;\n"
        "px raw/ref: the pixel sample rays (Mrays/s); gath k/s: pixel samples per second of "
        "capture time.\n");

    // ---- JSON lines.
    std::ofstream json_file;
    if (!json_path.empty()) json_file.open(json_path, std::ios::app);
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    fmt::print("\n");
    for (const Meta& m : g_meta) {
        const auto it = rep.medians.find(m.name);
        if (it == rep.medians.end()) continue;
        const auto& run = it->second;
        const BenchScene* s = nullptr;
        for (const auto& sp : scenes)
            if (sp->name == m.scene) s = sp.get();
        nlohmann::json j;
        j["name"] = m.kind;
        j["benchmark"] = m.name;
        j["scene"] = m.scene;
        j["triangles"] = s ? s->sim->triangle_count() : 0;
        j["threads"] = m.threads;
        j["statistic"] = "median";
        j["repetitions"] = reps;
        j["time_ms"] = run.GetAdjustedRealTime();
        for (const auto& [k, v] : run.counters) j[k] = double(v);
        if (m.kind == "pulse") {
            const double ph = j.value("photons_per_s", 0.0);
            const double inc = counter(
                rep, bench_name("photons_raw_incoherent", m.scene, m.threads), "rays_per_s");
            const double coh =
                counter(rep, bench_name("photons_raw_coherent", m.scene, m.threads), "rays_per_s");
            if (!std::isnan(inc)) j["ratio_to_raw_incoherent"] = ph / inc;
            if (!std::isnan(coh)) j["ratio_to_raw_coherent"] = ph / coh;
        }
        j["cpu"] = cpu;
        j["nproc"] = ncpu;
        j["commit"] = commit;
        j["build_commit"] = PHOTONGATE_GIT_COMMIT;  // HEAD when CMake last configured the build
        j["time"] = stamp;
        const std::string line = j.dump();
        fmt::print("{}\n", line);
        if (json_file) json_file << line << '\n';
    }
    scenes.clear();
    std::error_code ec;
    fs::remove_all(tmp, ec);
    return 0;
}
