#include "sim/sim_stage.h"

#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_pipeline.h>
#include <oneapi/tbb/task_arena.h>

#include <chrono>
#include <glm/geometric.hpp>
#include <mutex>

#include "sim/capture/time_binning.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/core/slot_pool.h"
#include "sim/core/version.h"
#include "sim/cube_writer.h"
#include "sim/pulse_spool.h"
#include "sim/resume_journal.h"
#include "sim/scene/crs.h"
#include "sim/trace/embree_scene.h"

namespace photongate::sim {
namespace {

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t0) {
    return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// Fixed work-unit sizes: batch boundaries never depend on the thread count.
constexpr uint32_t kPhotonBatch = 4096;
constexpr uint32_t kPixelChunk = 16;

}  // namespace

// Everything one in-flight pulse needs, reused pulse after pulse.
struct PulseWorkspace {
    PhotonMap map;
    PhotonMap volume_map;  // interactions in media (scenes with media)
    std::vector<PhotonStore> batch_store, batch_volume;
    std::vector<ForwardStats> batch_stats;
    std::vector<SpanBuffer> chunk_spans;
    std::vector<CaptureStats> chunk_stats;
    std::vector<SampleSet> sets;            // this pulse's capture sample sets
    PhotonStore pilot_store, pilot_volume;  // the indirect pilot's photons
};

struct Simulator::Impl {
    explicit Impl(Scene s) : scene(std::move(s)) {}
    Scene scene;
    std::unique_ptr<EmbreeScene> tracer;
    BinKernel kernel;
    double weight_per_photon = 0;
    std::string crs_wkt;
    // The direct samples' beam densities along rows and columns (the beam axis is fixed in the
    // receiver frame: both are rigid in the instrument frame). Empty: uniform.
    std::optional<AxisDensity> direct_u, direct_v;
    // The sun as the capture sees it, when it is up.
    std::optional<PassiveSource> passive;
    // The atmosphere's step grid and binned pulse, when it backscatters.
    std::optional<AtmosphereGrid> atmosphere_grid;
    // Each worker thread's capture scratch, owned here so it lives exactly as long as the
    // kernel its histogram refers to.
    mutable tbb::enumerable_thread_specific<CaptureWorkspace> capture_ws;
};

std::optional<EnuRect> view_region(const SimConfig& cfg) {
    // Sample the emission times of every task, take the beam's and the focal plane's extreme
    // rays, and intersect them with horizontal planes bracketing the terrain.
    const auto& src = cfg.instrument.source;
    const auto& rx = cfg.instrument.receiver;
    const FocalPlane& fp = rx.focal_plane;
    const double beam_half =
        src.beam == BeamProfile::kGaussian ? 1.5 * src.divergence.value() : src.divergence.value();
    std::vector<std::pair<glm::dvec3, glm::dvec3>> probes;  // (origin, dir) in instr frame
    for (double sx : {-1.0, 0.0, 1.0})
        for (double sy : {-1.0, 0.0, 1.0}) {
            probes.push_back(
                {src.position_instr,
                 src.q_instr_from_src * glm::normalize(glm::dvec3(std::tan(sx * beam_half),
                                                                  std::tan(sy * beam_half), 1.0))});
            probes.push_back(
                {rx.position_instr,
                 rx.q_instr_from_rx * fp.los_rx(sx < 0 ? 0 : (sx > 0 ? fp.rows : 0.5 * fp.rows),
                                                sy < 0 ? 0 : (sy > 0 ? fp.cols : 0.5 * fp.cols))});
        }
    EnuRect r{1e30, 1e30, -1e30, -1e30};
    const double margin = cfg.simulation.view_margin_m;
    for (const auto& task : cfg.tasks) {
        const uint64_t steps = std::min<uint64_t>(task.pulses, 4096);
        for (uint64_t k = 0; k < steps; ++k) {
            const double t =
                task.start_s + (steps > 1 ? double(k) * (task.pulses - 1) / (steps - 1) : 0.0) /
                                   cfg.instrument.source.prf_hz;
            const PlatformState st = platform_state(cfg.platform, t);
            for (const auto& [o, d] : probes) {
                const glm::dvec3 o_enu = st.enu_from_instr.apply_point(o),
                                 d_enu = st.enu_from_instr.apply_dir(d);
                for (double z : {cfg.simulation.terrain_min_m, cfg.simulation.terrain_max_m}) {
                    if (o_enu.z <= z) {
                        r.min_e = std::min(r.min_e, o_enu.x), r.max_e = std::max(r.max_e, o_enu.x);
                        r.min_n = std::min(r.min_n, o_enu.y), r.max_n = std::max(r.max_n, o_enu.y);
                        continue;
                    }
                    if (d_enu.z > -1e-3) return std::nullopt;  // can reach the horizon
                    const double s = (z - o_enu.z) / d_enu.z;
                    const glm::dvec3 p = o_enu + s * d_enu;
                    r.min_e = std::min(r.min_e, p.x), r.max_e = std::max(r.max_e, p.x);
                    r.min_n = std::min(r.min_n, p.y), r.max_n = std::max(r.max_n, p.y);
                }
            }
        }
    }
    r.min_e -= margin, r.min_n -= margin, r.max_e += margin, r.max_n += margin;
    return r;
}

namespace {
bool has_dem(const SceneConfig& s) {
    return std::any_of(s.geometry.begin(), s.geometry.end(),
                       [](const auto& g) { return std::holds_alternative<DemGeometry>(g); });
}
}  // namespace

Simulator::Simulator(const SimConfig& cfg)
    : cfg_(cfg),
      impl_(std::make_unique<Impl>(
          build_scene(cfg.scene, has_dem(cfg.scene) ? view_region(cfg) : std::nullopt))) {
    if (impl_->scene.triangle_count == 0)
        throw InputError("scene", "the scene has no triangles in view");
    impl_->tracer = std::make_unique<EmbreeScene>(impl_->scene);
    impl_->kernel = BinKernel(cfg.instrument.source.pulse, cfg.instrument.gate);
    impl_->weight_per_photon =
        cfg.instrument.source.photons_per_pulse() / double(cfg.simulation.photons_per_pulse);
    impl_->crs_wkt = products_crs_wkt(cfg.scene);
    if (cfg.scene.sun && cfg.scene.sun->up()) {
        const Sun& sun = *cfg.scene.sun;
        PassiveSource ps;
        ps.to_sun_enu = sun.direction_enu();
        ps.irradiance_w_m2 =
            sun.irradiance_w_m3 * cfg.instrument.receiver.filter_bandwidth_m * sun.transmission;
        ps.photon_energy_j = photon_energy(cfg.instrument.source.wavelength).value();
        ps.cos_disk_radius = std::cos(Sun::kAngularRadiusRad);
        ps.disk_solid_angle_sr = Sun::solid_angle_sr();
        if (ps.irradiance_w_m2 > 0.0) impl_->passive = ps;
    }
    if (cfg.scene.atmosphere.backscatters())
        impl_->atmosphere_grid.emplace(impl_->kernel, cfg.instrument.gate.delta_s,
                                       cfg.instrument.source.pulse);
    if (cfg.simulation.estimator == Estimator::kDirectIndirect &&
        cfg.simulation.direct.beam_importance &&
        cfg.instrument.source.beam == BeamProfile::kGaussian) {
        // The beam axis as the receiver sees it (far field: bi-static parallax is ignored, which
        // costs efficiency, never correctness). Where the beam spans several pixels the density
        // is the beam's own law: the weights are then constant up to the geometry's slow terms
        // and a pixel's count nearly exact (flat plane, 32×32: 0.06 % rms per bright pixel with
        // 2×2 samples, against 1.0 % at 1.5× the width). Where one or two pixels hold the beam,
        // 1.2× its width: the samples then also spread the footprint's range (peer survey:
        // range std 0.87 mm at 1.2×, 1.18 mm at 1×, 0.92 mm at 1.5×). A top-hat beam is flat
        // inside its cone: uniform samples suit it better.
        const auto& src = cfg.instrument.source;
        const auto& rx = cfg.instrument.receiver;
        const glm::dvec3 axis =
            glm::conjugate(rx.q_instr_from_rx) * (src.q_instr_from_src * glm::dvec3(0, 0, 1));
        if (axis.z > 0.1) {
            const FocalPlane& fp = rx.focal_plane;
            const double sigma =
                (beam_span_pixels(cfg.instrument) > 2.0 ? 1.0 : 1.2) * 0.5 * src.divergence.value();
            impl_->direct_u.emplace(fp.rows, fp.u_of(0), fp.ifov_x_rad, axis.x / axis.z, sigma);
            impl_->direct_v.emplace(fp.cols, fp.v_of(0), fp.ifov_y_rad, axis.y / axis.z, sigma);
        }
    }
}

Simulator::~Simulator() = default;

const Scene& Simulator::scene() const {
    return impl_->scene;
}
uint64_t Simulator::triangle_count() const {
    return impl_->scene.triangle_count;
}

void PulseWorkspaceDeleter::operator()(PulseWorkspace* ws) const {
    delete ws;
}

PulseWorkspacePtr Simulator::make_workspace() const {
    PulseWorkspacePtr ws(new PulseWorkspace);
    const uint64_t n_batches =
        (cfg_.simulation.photons_per_pulse + kPhotonBatch - 1) / kPhotonBatch;
    ws->batch_store.resize(n_batches);
    ws->batch_volume.resize(cfg_.scene.media.empty() ? 0 : n_batches);
    ws->batch_stats.resize(n_batches);
    const uint32_t pixels = cfg_.instrument.receiver.focal_plane.pixels();
    const uint32_t n_chunks = (pixels + kPixelChunk - 1) / kPixelChunk;
    ws->chunk_spans.resize(n_chunks);
    ws->chunk_stats.resize(n_chunks);
    return ws;
}

double Simulator::gate_start(const glm::dvec3& source_enu,
                             const RigidTransform& enu_from_rx) const {
    const GateConfig& g = cfg_.instrument.gate;
    if (g.mode == GateConfig::Mode::kFixed) return g.start_s;
    // Range tracking: trace the receiver's optical axis to the scene.
    const Ray ray{enu_from_rx.translation, enu_from_rx.apply_dir(glm::dvec3(0, 0, 1)), 1e30};
    Hit hit;
    impl_->tracer->intersect(std::span<const Ray>(&ray, 1), std::span<Hit>(&hit, 1), false);
    if (!hit.valid) {
        if (g.fallback_start_s) return *g.fallback_start_s;
        return std::max(0.0,
                        2.0 * enu_from_rx.translation.z / kSpeedOfLight_mps - 0.5 * g.window_s);
    }
    const double path = glm::length(hit.p_enu - source_enu) + hit.t_m;
    return std::max(0.0, path / kSpeedOfLight_mps + g.offset_s - 0.5 * g.window_s);
}

void Simulator::simulate_pulse(uint64_t index, uint32_t task, double t_s, PulseWorkspace& ws,
                               PulseOutput& out) const {
    const SimConfig& c = cfg_;
    const auto& src = c.instrument.source;
    const auto& rx = c.instrument.receiver;
    const PlatformState st = platform_state(c.platform, t_s, index);
    const RigidTransform enu_from_src =
        st.enu_from_instr * RigidTransform{src.q_instr_from_src, src.position_instr};
    const RigidTransform enu_from_rx =
        st.enu_from_instr * RigidTransform{rx.q_instr_from_rx, rx.position_instr};

    PulseRecord& rec = out.record;
    rec = PulseRecord{};
    rec.index = index;
    rec.task = task;
    rec.emission_time_s = t_s;
    rec.gate_start_s = gate_start(enu_from_src.translation, enu_from_rx);
    rec.platform_position_enu = st.enu_from_body.translation;
    rec.q_enu_from_body = st.enu_from_body.rotation;
    rec.reported_position_enu = st.reported_enu_from_body.translation;
    rec.reported_q_enu_from_body = st.reported_enu_from_body.rotation;
    rec.flight_line = st.flight_line;
    rec.mount_angles_rad = st.mount_angles_rad;
    rec.source_position_enu = enu_from_src.translation;
    rec.q_enu_from_src = enu_from_src.rotation;
    rec.receiver_position_enu = enu_from_rx.translation;
    rec.q_enu_from_rx = enu_from_rx.rotation;

    const bool direct = c.simulation.estimator == Estimator::kDirectIndirect;
    // Beside the direct solver, photons carry only light that has bounced at least once: none
    // when paths end at the first surface or the scene is one plane without media (it cannot
    // light itself).
    const Media& media = impl_->scene.media;
    const bool shoot =
        !direct || (c.simulation.max_bounces > 1 && (!impl_->scene.planar || !media.empty()));

    // Forward pass: photon batches in parallel, concatenated in batch order.
    auto t0 = clock_type::now();
    ForwardPassParams fp;
    fp.tracer = impl_->tracer.get();
    fp.scene = &impl_->scene;
    fp.emitter = Emitter(src, enu_from_src.translation, enu_from_src.rotation);
    fp.receiver_enu = enu_from_rx.translation;
    fp.weight_per_photon = impl_->weight_per_photon;
    // A photon whose earliest arrival is later than this cannot put anything into the gate.
    fp.drop_after_s = rec.gate_start_s + c.instrument.gate.duration_s() - src.pulse.support_lo_s();
    fp.max_bounces = c.simulation.max_bounces;
    fp.min_stored_bounce = direct ? 1 : 0;
    fp.seed = c.simulation.seed;
    fp.pulse = index;
    PhotonStore& store = ws.map.store();
    store.clear();
    PhotonStore& volume = ws.volume_map.store();
    volume.clear();
    PhotonStore* const volume_out = media.empty() ? nullptr : &volume;
    out.forward = ForwardStats{};
    out.indirect_skipped = false;
    out.indirect_share_bound = 0.0;
    if (shoot) {
        const uint64_t n_photons = c.simulation.photons_per_pulse;
        uint64_t first_rest = 0;
        if (direct && c.simulation.indirect.min_share > 0.0) {
            // The pilot: the pulse's first photons. Upper bound on the energy reaching later
            // surfaces, relative to the first: its weight plus 3 Poisson sigmas of its count
            // (the rule of three when there is none).
            const uint32_t pilot =
                uint32_t(std::min<uint64_t>(c.simulation.indirect.pilot_photons, n_photons));
            ws.pilot_store.clear();
            ws.pilot_volume.clear();
            ForwardStats ps;
            trace_photon_batch(fp, 0, pilot, ws.pilot_store, ps,
                               volume_out ? &ws.pilot_volume : nullptr);
            out.forward.merge(ps);
            const double later_ub =
                ps.later_hit_weight +
                3.0 * fp.weight_per_photon * std::max(1.0, std::sqrt(double(ps.later_hits)));
            out.indirect_share_bound =
                ps.first_hit_weight > 0.0 ? later_ub / ps.first_hit_weight : 0.0;
            if (out.indirect_share_bound < c.simulation.indirect.min_share) {
                out.indirect_skipped = true;
            } else {
                store.append(ws.pilot_store);
                if (volume_out) volume.append(ws.pilot_volume);
                first_rest = pilot;
            }
        }
        if (!out.indirect_skipped && first_rest < n_photons) {
            const size_t n_batches =
                size_t((n_photons - first_rest + kPhotonBatch - 1) / kPhotonBatch);
            tbb::parallel_for(
                tbb::blocked_range<size_t>(0, n_batches, 1),
                [&](const tbb::blocked_range<size_t>& r) {
                    for (size_t b = r.begin(); b != r.end(); ++b) {
                        ws.batch_store[b].clear();
                        ws.batch_stats[b] = ForwardStats{};
                        if (volume_out) ws.batch_volume[b].clear();
                        const uint64_t first = first_rest + b * kPhotonBatch;
                        const uint32_t count =
                            uint32_t(std::min<uint64_t>(kPhotonBatch, n_photons - first));
                        trace_photon_batch(fp, first, count, ws.batch_store[b], ws.batch_stats[b],
                                           volume_out ? &ws.batch_volume[b] : nullptr);
                    }
                },
                tbb::simple_partitioner());
            for (size_t b = 0; b < n_batches; ++b) {
                store.append(ws.batch_store[b]);
                if (volume_out) volume.append(ws.batch_volume[b]);
                out.forward.merge(ws.batch_stats[b]);
            }
        }
    }
    out.shoot_s = seconds_since(t0);

    t0 = clock_type::now();
    if (store.size() > 0) ws.map.build();
    if (volume.size() > 0) ws.volume_map.build();
    out.build_s = seconds_since(t0);

    // Backward pass: pixel chunks in parallel, concatenated in pixel order. The sample sets are
    // rebuilt in place (their solver lists keep their capacity).
    size_t n_sets = 0;
    auto next_set = [&]() -> SampleSet& {
        if (ws.sets.size() <= n_sets) ws.sets.emplace_back();
        SampleSet& set = ws.sets[n_sets++];
        set.solvers.clear();
        set.source = nullptr;
        set.shadow_rays = true;
        set.passive = false;
        set.volume = false;
        return set;
    };
    // A set sampling its pixels uniformly: an existing one, or a new one on `stream`.
    auto uniform_set = [&](uint32_t stream) -> SampleSet& {
        for (size_t k = 0; k < n_sets; ++k)
            if (ws.sets[k].sampling.u == nullptr && ws.sets[k].sampling.v == nullptr)
                return ws.sets[k];
        SampleSet& set = next_set();
        set.sampling = PixelSampling{c.simulation.samples_per_pixel_side,
                                     c.simulation.jitter_samples, nullptr, nullptr};
        set.stream = stream;
        return set;
    };
    const bool mirrors = impl_->scene.materials.any_delta();
    const bool sun_up = impl_->passive.has_value();
    // Without the direct solver, a scene with mirrors keeps its sample rays even when no photon
    // was stored: they find the mirrors whose source images the pixels add. Stream 0 (the first
    // set) keeps the photon-map cubes as they were.
    if (store.size() > 0 || volume.size() > 0 || (mirrors && !direct)) {
        SampleSet& set = uniform_set(0);
        if (store.size() > 0)
            set.solvers.emplace_back(
                PhotonMapSolver(c.simulation.gather, impl_->scene, ws.map, direct ? 1 : 0));
        if (volume.size() > 0) {
            set.solvers.emplace_back(VolumePhotonSolver(
                c.simulation.volume_gather_radius_m, impl_->scene, ws.volume_map, direct ? 1 : 0));
            set.volume = true;
        }
    }
    if (direct) {
        SampleSet& set = next_set();
        set.sampling =
            PixelSampling{c.simulation.direct.samples_per_pixel_side, c.simulation.jitter_samples,
                          impl_->direct_u ? &*impl_->direct_u : nullptr,
                          impl_->direct_v ? &*impl_->direct_v : nullptr};
        set.stream = 1;
        set.solvers.emplace_back(DirectSolver(impl_->scene, fp.emitter, src.photons_per_pulse()));
        if (!media.empty()) {
            // Steps of a quarter of a gate bin and of the pulse's σ in range.
            const double step_m = 0.25 * kSpeedOfLight_mps *
                                  std::min(c.instrument.gate.delta_s, src.pulse.stddev_s());
            set.solvers.emplace_back(MediaSolver(impl_->scene, fp.emitter, src.photons_per_pulse(),
                                                 std::max(step_m, 1e-3)));
            set.volume = true;
        }
        set.source = &fp.emitter;
        // No shadow ray where it cannot be blocked: a planar scene, or a co-axial point source
        // (emission point = receiver), whose shadow ray would retrace the sample ray that found
        // the hit as its first surface.
        const bool coaxial =
            glm::length(enu_from_src.translation - enu_from_rx.translation) < 1e-6 &&
            src.exit_aperture_radius_m == 0.0;
        set.shadow_rays = !impl_->scene.planar && !coaxial;
    }
    // The passive background from uniform samples over each pixel (the beam-following direct
    // samples would be unbiased too, but their weights vary across a pixel the sunlit scene
    // fills evenly).
    if (sun_up) uniform_set(2).passive = true;
    // The atmosphere's return (Measures equation) on the direct set, whose samples follow the
    // beam as its integrand does far out; else on a uniform set.
    if (impl_->atmosphere_grid) {
        SampleSet* host = nullptr;
        for (size_t k = 0; k < n_sets && !host; ++k)
            if (ws.sets[k].source) host = &ws.sets[k];
        if (!host) host = &uniform_set(3);
        host->volume = true;
        host->solvers.emplace_back(AtmosphereSolver(
            impl_->scene, fp.emitter, src.photons_per_pulse(), rx.optics_transmission,
            10.0 * rx.aperture_diameter_m, *impl_->atmosphere_grid));
    }
    const std::span<const SampleSet> sets(ws.sets.data(), n_sets);
    CaptureParams cp;
    cp.tracer = impl_->tracer.get();
    cp.sets = sets;
    cp.receiver = &rx;
    cp.simulation = &c.simulation;
    cp.enu_from_rx = enu_from_rx;
    cp.gate_start_s = rec.gate_start_s;
    cp.gate_delta_s = c.instrument.gate.delta_s;
    cp.seed = c.simulation.seed;
    cp.pulse = index;
    cp.scene = &impl_->scene;
    if (mirrors) {
        cp.mirrors = true;
        cp.mirror_images = MirrorImageSource{&fp.emitter, src.photons_per_pulse()};
    }
    out.background_rate_hz.assign(rx.focal_plane.pixels(), 0.0f);
    if (sun_up) {
        cp.passive = &*impl_->passive;
        cp.background_hz = out.background_rate_hz.data();
    }
    const uint32_t pixels = rx.focal_plane.pixels();
    const size_t n_chunks = ws.chunk_spans.size();
    if (n_sets > 0) {
        auto capture_chunks = [&](const tbb::blocked_range<size_t>& r) {
            CaptureWorkspace& cws = impl_->capture_ws.local();
            for (size_t k = r.begin(); k != r.end(); ++k) {
                cws.histogram.use(&impl_->kernel);
                ws.chunk_spans[k].clear();
                ws.chunk_stats[k] = CaptureStats{};
                const uint32_t first = uint32_t(k) * kPixelChunk;
                capture_pixels(cp, first, std::min(kPixelChunk, pixels - first), cws,
                               ws.chunk_spans[k], ws.chunk_stats[k]);
            }
        };
        // A single chunk (a small focal plane) runs here: a parallel_for would cost more than it.
        if (n_chunks == 1)
            capture_chunks(tbb::blocked_range<size_t>(0, 1, 1));
        else
            tbb::parallel_for(tbb::blocked_range<size_t>(0, n_chunks, 1), capture_chunks,
                              tbb::simple_partitioner());
    } else {
        for (auto& s : ws.chunk_spans) s.clear();
        for (auto& s : ws.chunk_stats) s = CaptureStats{};
    }
    out.spans.clear();
    out.capture = CaptureStats{};
    for (size_t k = 0; k < n_chunks; ++k) {
        out.spans.append(ws.chunk_spans[k]);
        out.capture.merge(ws.chunk_stats[k]);
    }
    rec.total_counts = out.spans.total_counts;
}

CubeHeader Simulator::cube_header(const std::string& resolved) const {
    const SimConfig& c = cfg_;
    CubeHeader h;
    const auto& fp = c.instrument.receiver.focal_plane;
    h.rows = fp.rows, h.cols = fp.cols, h.n_bins = c.instrument.gate.n_bins;
    h.n_pulses = c.total_pulses();
    h.gate_start_s = c.instrument.gate.start_s;
    h.gate_stop_s = c.instrument.gate.stop_s;
    h.gate_mode = c.instrument.gate.mode == GateConfig::Mode::kFixed ? "fixed" : "range_tracking";
    const char* motions[] = {"static", "trajectory", "flight_lines"};
    h.motion = motions[c.platform.motion.index()];
    const char* mounts[] = {"static", "sinusoidal", "triangle", "conical"};
    h.mount = mounts[c.platform.mount.index()];
    h.lever_arm_body_m = c.platform.lever_arm_body;
    h.q_body_from_boresight = c.platform.q_body_from_boresight;
    h.source_position_instr_m = c.instrument.source.position_instr;
    h.q_instr_from_src = c.instrument.source.q_instr_from_src;
    h.receiver_position_instr_m = c.instrument.receiver.position_instr;
    h.q_instr_from_rx = c.instrument.receiver.q_instr_from_rx;
    h.gate_delta_s = c.instrument.gate.delta_s;
    h.wavelength_m = c.instrument.source.wavelength.value();
    h.pulse_shape = c.instrument.source.pulse.name();
    h.pulse_fwhm_s = c.instrument.source.pulse.fwhm_s();
    h.pulse_sigma_s = c.instrument.source.pulse.stddev_s();
    tabulate_pulse_cdf(c.instrument.source.pulse, h.pulse_cdf_t_s, h.pulse_cdf);
    h.beam_profile = c.instrument.source.beam == BeamProfile::kGaussian ? "gaussian" : "top_hat";
    h.divergence_rad = c.instrument.source.divergence.value();
    h.pulse_energy_j = c.instrument.source.pulse_energy.value();
    h.photons_per_pulse_emitted = c.instrument.source.photons_per_pulse();
    h.photons_per_pulse_modeled = c.simulation.photons_per_pulse;
    h.ifov_x_rad = fp.ifov_x_rad, h.ifov_y_rad = fp.ifov_y_rad;
    h.aperture_diameter_m = c.instrument.receiver.aperture_diameter_m;
    h.optics_transmission = c.instrument.receiver.optics_transmission;
    h.origin_lat_deg = c.scene.origin.lat_rad / kDegToRad;
    h.origin_lon_deg = c.scene.origin.lon_rad / kDegToRad;
    h.origin_h_m = c.scene.origin.h_m;
    h.crs_wkt = impl_->crs_wkt;
    h.seed = c.simulation.seed;
    h.config_json = resolved;
    h.software_version = software_version();
    return h;
}

std::vector<glm::dvec3> Simulator::pixel_los_rx() const {
    const auto& fp = cfg_.instrument.receiver.focal_plane;
    std::vector<glm::dvec3> los;
    for (uint32_t r = 0; r < fp.rows; ++r)
        for (uint32_t c = 0; c < fp.cols; ++c) los.push_back(fp.los_rx(r + 0.5, c + 0.5));
    return los;
}

CubeSink::CubeSink(std::filesystem::path path, const PrecompressedChunks* pre)
    : path_(std::move(path)), pre_(pre) {}
CubeSink::~CubeSink() = default;

void CubeSink::begin(const CubeHeader& h, const std::vector<glm::dvec3>& los_rx, size_t) {
    writer_ = std::make_unique<CubeWriter>(path_, h, los_rx, pre_);
}

void CubeSink::consume(size_t, const PulseOutput& o) {
    writer_->write_pulse(o.record, o.spans, o.background_rate_hz);
}

void CubeSink::finish() {
    writer_->finish();
}

uint64_t CubeSink::append_spool(const std::filesystem::path& spool) {
    PG_CHECK(writer_ != nullptr);
    SpoolReader in(spool);
    PulseOutput o;
    uint64_t n = 0;
    while (in.next(o)) {
        if (o.record.index != writer_->pulses_written())
            throw InputError(spool.string(),
                             fmt::format("holds pulse {} where the cube continues at pulse {}",
                                         o.record.index, writer_->pulses_written()));
        writer_->write_pulse(o.record, o.spans, o.background_rate_hz);
        ++n;
    }
    return n;
}

uint64_t CubeSink::pulses() const {
    return writer_ ? writer_->pulses_written() : 0;
}
uint64_t CubeSink::values() const {
    return writer_ ? writer_->values_written() : 0;
}

PulseRange PulseRange::share(uint64_t total, int rank, int ranks) {
    PG_CHECK(ranks > 0 && rank >= 0 && rank < ranks);
    const uint64_t base = total / uint64_t(ranks), extra = total % uint64_t(ranks),
                   r = uint64_t(rank);
    return {r * base + std::min(r, extra), base + (r < extra)};
}

void SimulateStats::merge(const SimulateStats& o) {
    pulses += o.pulses, values += o.values, spans += o.spans;
    triangles = std::max(triangles, o.triangles);
    forward.merge(o.forward);
    capture.merge(o.capture);
    total_counts += o.total_counts;
    wall_s = std::max(wall_s, o.wall_s), setup_s = std::max(setup_s, o.setup_s);
    shoot_s += o.shoot_s, build_s += o.build_s, write_s += o.write_s;
    photon_passes += o.photon_passes;
    indirect_skipped += o.indirect_skipped;
    indirect_skipped_bound_max = std::max(indirect_skipped_bound_max, o.indirect_skipped_bound_max);
    indirect_skipped_bound_sum += o.indirect_skipped_bound_sum;
}

SimulateStats run_simulate(const SimConfig& cfg, const std::string& resolved,
                           const SimulateOptions& opt, Progress& progress) {
    CubeSink sink(opt.output);
    if (!opt.journal) {
        SimulateStats stats = simulate_into(cfg, resolved, opt.threads, progress, sink);
        stats.values = sink.values();
        return stats;
    }
    ResumeJournal journal = open_pulse_journal(opt.output, resolved + "\n" + opt.input_files,
                                               cfg.total_pulses(), opt.resume);
    if (!journal.opened_note().empty()) log::info("simulate", "{}", journal.opened_note());
    JournaledSink journaled(sink, journal, progress);
    SimulateStats stats = simulate_into(cfg, resolved, opt.threads, progress, journaled,
                                        PulseRange{journal.resumed()});
    stats.values = sink.values();
    stats.resumed = journal.resumed();
    return stats;
}

SimulateStats simulate_into(const SimConfig& cfg, const std::string& resolved, int threads_opt,
                            Progress& progress, PulseSink& sink, PulseRange range) {
    const auto t_start = clock_type::now();
    const int threads = threads_opt > 0 ? threads_opt : int(tbb::info::default_concurrency());
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));

    if (const std::string caveat = estimator_caveat(cfg); !caveat.empty())
        log::warn("simulate", "{}", caveat);
    Simulator sim(cfg);
    SimulateStats stats;
    stats.triangles = sim.triangle_count();
    // Tokens in flight, each carrying up to `group` consecutive pulses: a small focal plane with
    // few photons makes a pulse cost microseconds, less than a pipeline hand-off, so such pulses
    // travel in groups (the pipeline's order and every pulse's RNG streams are unchanged, so
    // the output is the same for any grouping).
    const size_t tokens = size_t(threads) + 1;
    const bool cheap = cfg.instrument.receiver.focal_plane.pixels() <= 16 &&
                       cfg.simulation.photons_per_pulse <= 4096;
    const size_t group = cheap ? 32 : 1;
    sink.begin(sim.cube_header(resolved), sim.pixel_los_rx(), tokens * group);
    stats.setup_s = seconds_since(t_start);

    struct Job {
        uint64_t index;
        uint32_t task;
        double t_s;
    };
    const uint64_t run_pulses = cfg.total_pulses();
    const uint64_t first = std::min(range.first, run_pulses);
    const uint64_t total =
        first + std::min(range.count, run_pulses - first);  // one past the last pulse
    uint32_t task = 0;
    uint64_t in_task = first,
             next = first;  // in_task: pulses before `next` not yet assigned a task

    struct Slot {
        std::vector<PulseWorkspacePtr> ws;
        std::vector<PulseOutput> out;
        std::vector<Job> jobs;
        size_t id = 0;  // slot ids id·group + i address the sink's per-pulse state
    };
    std::vector<Slot> slots(tokens);
    for (size_t i = 0; i < tokens; ++i) {
        slots[i].id = i;
        slots[i].out.resize(group);
        for (size_t k = 0; k < group; ++k) slots[i].ws.push_back(sim.make_workspace());
    }
    SlotPool<Slot> pool(slots);

    tbb::parallel_pipeline(
        tokens, tbb::make_filter<void, Slot*>(
                    tbb::filter_mode::serial_in_order,
                    [&](tbb::flow_control& fc) -> Slot* {
                        if (next >= total) {
                            fc.stop();
                            return nullptr;
                        }
                        Slot* s = pool.take();
                        s->jobs.clear();
                        while (next < total && s->jobs.size() < group) {
                            while (in_task >= cfg.tasks[task].pulses)
                                in_task -= cfg.tasks[task].pulses, ++task;
                            s->jobs.push_back({next, task,
                                               cfg.tasks[task].start_s +
                                                   double(in_task) / cfg.instrument.source.prf_hz});
                            ++next, ++in_task;
                        }
                        return s;
                    }) &
                    tbb::make_filter<Slot*, Slot*>(
                        tbb::filter_mode::parallel,
                        [&](Slot* s) {
                            for (size_t k = 0; k < s->jobs.size(); ++k) {
                                const Job& j = s->jobs[k];
                                sim.simulate_pulse(j.index, j.task, j.t_s, *s->ws[k], s->out[k]);
                                sink.process(s->id * group + k, s->out[k]);
                            }
                            return s;
                        }) &
                    tbb::make_filter<Slot*, void>(tbb::filter_mode::serial_in_order, [&](Slot* s) {
                        for (size_t k = 0; k < s->jobs.size(); ++k) {
                            const PulseOutput& o = s->out[k];
                            const auto w0 = clock_type::now();
                            sink.consume(s->id * group + k, o);
                            stats.write_s += seconds_since(w0);
                            stats.photon_passes += o.forward.launched > 0;
                            if (o.indirect_skipped) {
                                ++stats.indirect_skipped;
                                stats.indirect_skipped_bound_max = std::max(
                                    stats.indirect_skipped_bound_max, o.indirect_share_bound);
                                stats.indirect_skipped_bound_sum += o.indirect_share_bound;
                            }
                            stats.forward.merge(o.forward);
                            stats.capture.merge(o.capture);
                            stats.shoot_s += o.shoot_s;
                            stats.build_s += o.build_s;
                            stats.total_counts += o.spans.total_counts;
                            stats.spans += o.spans.row.size();
                            ++stats.pulses;
                            progress.advance();
                        }
                        pool.give(s);
                    }));
    const auto w0 = clock_type::now();
    sink.finish();
    stats.write_s += seconds_since(w0);
    stats.wall_s = seconds_since(t_start);
    return stats;
}

}  // namespace photongate::sim
