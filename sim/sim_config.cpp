#include "sim/sim_config.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>

namespace photongate::sim {
namespace {

// The direct samples' default: enough for ~16 samples across a beam that one pixel holds whole
// (its 1/e² diameter 2θ_d at most one IFOV: the peer survey's 0.3 mrad beam in a 0.6 mrad
// pixel), 2×2 when a Gaussian beam spans several pixels, whose integrands are then smooth; 4×4
// for a top-hat, whose hard edge cuts its edge pixels (their error falls as n^-3/2).
uint32_t default_direct_samples(const InstrumentConfig& instrument) {
    if (instrument.source.beam == BeamProfile::kTopHat) return 4;
    const double beam_pixels = beam_span_pixels(instrument);
    return beam_pixels <= 1.0 ? 4u : (beam_pixels <= 2.0 ? 3u : 2u);
}

SimulationConfig read_simulation(std::optional<ConfigReader> r,
                                 const InstrumentConfig& instrument) {
    SimulationConfig s;
    s.direct.samples_per_pixel_side = default_direct_samples(instrument);
    if (!r) return s;
    const std::string estimator =
        r->choice("estimator", "direct_indirect", {"direct_indirect", "photon_map"},
                  "direct_indirect: first bounce analytic, photon map for the rest; photon_map: "
                  "all from the photon map");
    s.estimator = estimator == "photon_map" ? Estimator::kPhotonMap : Estimator::kDirectIndirect;
    if (auto d = r->optional_child(
            "direct", "sampling of the first-bounce return (estimator direct_indirect)")) {
        if (s.estimator != Estimator::kDirectIndirect)
            r->fail(
                "direct",
                "is used only with estimator \"direct_indirect\" (estimator is \"photon_map\")");
        s.direct.samples_per_pixel_side = uint32_t(d->integer(
            "samples_per_pixel_side", s.direct.samples_per_pixel_side, Range::closed(1, 64),
            "n: n×n direct sample rays per pixel (default: top-hat 4; Gaussian 4, 3 or 2 as "
            "the beam's 1/e² diameter spans ≤ 1, ≤ 2 or more pixels)"));
        s.direct.beam_importance =
            d->boolean("beam_importance", true,
                       "place each pixel's direct samples by the beam's angular profile");
    }
    if (auto d = r->optional_child(
            "indirect",
            "skipping the indirect pass where it is negligible (estimator direct_indirect)")) {
        if (s.estimator != Estimator::kDirectIndirect)
            r->fail(
                "indirect",
                "is used only with estimator \"direct_indirect\" (estimator is \"photon_map\")");
        s.indirect.min_share =
            d->number("min_share", 0.01, Range::closed(0, 1),
                      "skip a pulse's indirect pass when the pilot's upper bound on its share of "
                      "the energy at surfaces is below this (0: never)");
        s.indirect.pilot_photons = uint32_t(d->integer(
            "pilot_photons", 1024, Range::closed(64, 1e6), "photons of the pilot that decides"));
    }
    s.photons_per_pulse = uint64_t(r->integer("photons_per_pulse", 200000, Range::closed(1, 1e10),
                                              "photons traced per pulse (N_model)"));
    s.seed = uint64_t(r->integer("seed", 1, Range::closed(0, 9.0e18), "random seed"));
    s.max_bounces = uint32_t(
        r->integer("max_bounces", 4, Range::closed(1, 64), "surface interactions per photon path"));
    // Memory guard: a pulse that can shoot photons stores up to one record (67 bytes: position,
    // direction, normal, weight, time, material, bounce) plus its kd-tree index (~16 bytes) per
    // surface hit, at least one per photon that reaches a surface. One pulse's store larger than
    // 80 % of this machine's memory would end in an out-of-memory kill, not a result: refused
    // now. (A planar scene under the direct + indirect estimator shoots none; the guard does not
    // know the scene yet and refuses there too: a budget that large is unused there anyway.)
    if (s.estimator == Estimator::kPhotonMap || s.max_bounces > 1) {
        constexpr double kBytesPerStoredPhoton = 83.0;
        const double need = double(s.photons_per_pulse) * kBytesPerStoredPhoton;
        const double ram = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
        if (ram > 0 && need > 0.8 * ram)
            r->fail(
                "photons_per_pulse",
                fmt::format(
                    "one pulse's photon map would take at least {:.1f} GiB ({:.0f} bytes a stored "
                    "photon), more than 80 % of this machine's {:.1f} GiB; at most {:.3g} photons "
                    "per pulse "
                    "here (the direct + indirect estimator needs far fewer: docs/physics.md)",
                    need / 1073741824.0, kBytesPerStoredPhoton, ram / 1073741824.0,
                    std::floor(0.8 * ram / kBytesPerStoredPhoton)));
    }
    s.samples_per_pixel_side =
        uint32_t(r->integer("samples_per_pixel_side", 2, Range::closed(1, 64),
                            "n: n×n stratified sample rays per pixel"));
    s.jitter_samples =
        r->boolean("jitter_samples", true, "jitter each stratified sample inside its stratum");
    s.terrain_min_m = r->meters("terrain_min_m", -500.0, Range::closed(-1e4, 1e4),
                                "lowest terrain height (ENU z) for the DEM view region")
                          .value();
    s.terrain_max_m = r->meters("terrain_max_m", 500.0, Range::closed(-1e4, 1e4),
                                "highest terrain height (ENU z) for the DEM view region")
                          .value();
    if (s.terrain_max_m < s.terrain_min_m)
        r->fail("terrain_max_m", "must be at least terrain_min_m");
    s.view_margin_m =
        r->meters("view_margin_m", 50.0, Range::closed(0, 1e5), "margin around the DEM view region")
            .value();
    s.span_trim_photons =
        r->number("span_trim_photons", 1e-9, Range::closed(0, 1e-3),
                  "expected photons each end of a pixel's span may drop (the pulse's far tails; "
                  "0 keeps every non-zero bin)");
    if (auto g = r->optional_child("gather", "photon-map radiance estimate")) {
        const int modes = g->has("radius_pixels") + g->has("radius_m") + g->has("k_nearest");
        if (modes > 1) g->fail("radius_pixels", "give one of radius_pixels, radius_m, k_nearest");
        if (g->has("radius_m")) {
            s.gather.mode = GatherConfig::Mode::kRadius;
            s.gather.radius_m = g->meters("radius_m", std::nullopt, Range::open_closed(0, 1e3),
                                          "fixed gather radius")
                                    .value();
        } else if (g->has("k_nearest")) {
            s.gather.mode = GatherConfig::Mode::kNearest;
            s.gather.k_nearest = uint32_t(g->integer(
                "k_nearest", std::nullopt, Range::closed(1, 4096), "photons per estimate"));
            s.gather.max_radius_m = g->meters("max_radius_m", 10.0, Range::open_closed(0, 1e3),
                                              "largest k-nearest radius")
                                        .value();
        } else {
            s.gather.radius_pixels =
                g->number("radius_pixels", 0.5, Range::open_closed(0, 100),
                          "gather radius in pixel footprints (√(ifov_x·ifov_y)·range)");
        }
        for (const char* k : {"radius_pixels", "radius_m", "k_nearest", "max_radius_m"})
            g->declare_consumed(k);
        s.gather.normal_cos_min =
            g->number("normal_cos_min", 0.5, Range::closed(-1, 1),
                      "least cosine between photon and sample surface normals");
    }
    if (auto g = r->optional_child(
            "volume_gather",
            "volume photon-map radiance estimate in media (docs/physics.md, Media)"))
        s.volume_gather_radius_m =
            g->meters("radius_m", 0.5, Range::open_closed(0, 1e3),
                      "gather sphere radius and march step along each sample ray")
                .value();
    return s;
}

std::vector<TaskConfig> read_tasks(ConfigReader& root, double prf_hz,
                                   const PlatformConfig& platform) {
    std::vector<TaskConfig> tasks;
    const auto spans = platform_time_spans(platform);
    const bool lines = std::holds_alternative<FlightPlan>(platform.motion);
    if (lines && !root.has("tasks")) {
        // Default: every flight line from start to end.
        root.declare_consumed("tasks");
        for (const auto& [a, b] : spans) {
            const uint64_t n = uint64_t(std::floor((b - a) * prf_hz + 1e-9)) + 1;
            tasks.push_back({a, n});
        }
        return tasks;
    }
    for (ConfigReader t : root.objects("tasks", 1, "time windows to simulate")) {
        TaskConfig task;
        task.start_s =
            t.seconds("start_s", 0.0, Range::closed(-1e9, 1e9), "first emission time").value();
        if (t.has("pulses") == t.has("stop_s"))
            t.fail("pulses", "give exactly one of pulses, stop_s");
        if (t.has("pulses")) {
            task.pulses = uint64_t(
                t.integer("pulses", std::nullopt, Range::closed(1, 1e9), "pulses in the window"));
            t.declare_consumed("stop_s");
        } else {
            const double stop =
                t.seconds("stop_s", std::nullopt, Range::closed(-1e9, 1e9), "end of the window")
                    .value();
            if (!(stop > task.start_s))
                t.fail("stop_s", fmt::format("must be after start_s = {:g} s", task.start_s));
            task.pulses = uint64_t(std::floor((stop - task.start_s) * prf_hz + 1e-9));
            if (task.pulses == 0)
                t.fail("stop_s", "the window holds no pulse at the source's prf_hz");
            t.declare_consumed("pulses");
        }
        // Every pulse of the window must lie on the trajectory (inside one flight line).
        const double last = task.start_s + double(task.pulses - 1) / prf_hz;
        if (!spans.empty()) {
            bool inside = false;
            for (const auto& [a, b] : spans)
                inside = inside || (task.start_s >= a - 1e-9 && last <= b + 1e-9);
            if (!inside) {
                std::string list;
                for (const auto& [a, b] : spans)
                    list += fmt::format("{}[{:g}, {:g}]", list.empty() ? "" : ", ", a, b);
                t.fail(
                    "start_s",
                    fmt::format("pulses from {:g} s to {:g} s are not all inside one span of the "
                                "platform's motion ({} s)",
                                task.start_s, last, list));
            }
        }
        tasks.push_back(task);
    }
    return tasks;
}

}  // namespace

double beam_span_pixels(const InstrumentConfig& instrument) {
    const FocalPlane& fp = instrument.receiver.focal_plane;
    return 2.0 * instrument.source.divergence.value() / std::sqrt(fp.ifov_x_rad * fp.ifov_y_rad);
}

std::string estimator_caveat(const SimConfig& cfg) {
    const SimulationConfig& sim = cfg.simulation;
    if (sim.estimator != Estimator::kPhotonMap ||
        sim.gather.mode != GatherConfig::Mode::kRadiusPixels)
        return {};
    const double span = beam_span_pixels(cfg.instrument);
    const double spacing = 1.0 / sim.samples_per_pixel_side;
    const double disks = kPi * std::pow(sim.gather.radius_pixels * sim.samples_per_pixel_side, 2);
    // Quantised by ~1/√N for N samples holding the spot: worth a word below N = 20 (> 20 %).
    if (!(span < spacing) || !(disks < 20.0)) return {};
    return fmt::format(
        "the beam's 1/e² diameter ({:.3g} pixels) is narrower than the spacing of the pixel "
        "samples ({:.3g} pixels): with the photon map each pulse's total rests on the ~{:.1f} "
        "samples whose gather disks hold the spot, so per-pulse totals are quantised (~{:.0f} %, "
        "unbiased over many pulses). simulation.estimator = \"direct_indirect\" follows the "
        "beam; more samples per pixel side or a larger gather radius also help",
        span, spacing, disks, 100.0 / std::sqrt(disks));
}

uint64_t SimConfig::total_pulses() const {
    uint64_t n = 0;
    for (const auto& t : tasks) n += t.pulses;
    return n;
}

SimConfig read_sim_config(ConfigReader root) {
    SimConfig c;
    c.scene = read_scene_config(root.child("scene", "scene geometry, materials, atmosphere"));
    ConfigReader instr = root.child("instrument", "source, receiver and gate");
    c.instrument.source = read_source(instr.child("source", "laser source"));
    c.instrument.receiver =
        read_receiver(instr.child("receiver", "receiver optics and focal plane"));
    c.instrument.gate = read_gate(instr.child("gate", "time gate"));
    if (c.scene.sun && c.scene.sun->up() && c.instrument.receiver.filter_bandwidth_m == 0.0)
        instr.child("receiver", "")
            .fail("filter_bandwidth_nm",
                  "is required when the sun is up (scene.sun): the solar background "
                  "scales with the optical filter's bandwidth; expected (0, 1000] nm");
    c.simulation =
        read_simulation(root.optional_child("simulation", "Monte Carlo settings"), c.instrument);
    c.platform =
        read_platform(root.child("platform", "platform motion, mount, jitter, navigation errors"),
                      LocalFrame(c.scene.origin), c.simulation.seed);
    c.tasks = read_tasks(root, c.instrument.source.prf_hz, c.platform);
    return c;
}

}  // namespace photongate::sim
