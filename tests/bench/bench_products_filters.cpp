// Products filters on a 1 M-point tile (issue 5 target: ground classification < 10 s on one
// core): the approximate progressive morphological filter and the density noise filter, median
// of N runs after a warm-up, printed as a table and JSON lines.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "products/ground.h"
#include "products/point_cloud.h"
#include "sim/core/rng.h"

namespace {

// A 1 km × 1 km tile at 1 point/m²: rolling terrain, 40 buildings, 2 % noise points.
std::vector<glm::dvec3> tile(size_t n) {
    photongate::Rng rng(1, 0, photongate::RngStream::kDetector, 9);
    std::vector<glm::dvec3> pts;
    pts.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        const double x = 1000 * rng.uniform(), y = 1000 * rng.uniform();
        double z = 10 * std::sin(x / 120) * std::cos(y / 90);
        const int bx = int(x / 150), by = int(y / 150);
        if ((bx + by) % 3 == 0 && std::fmod(x, 150) < 25 && std::fmod(y, 150) < 25) z += 9;
        if (rng.uniform() < 0.02) z += 40 * rng.uniform() - 5;
        pts.push_back({500000 + x, 4700000 + y, 300 + z});
    }
    return pts;
}

const std::vector<glm::dvec3>& points() {
    static const std::vector<glm::dvec3> p = tile(1'000'000);
    return p;
}

void BM_GroundApproximatePmf(benchmark::State& state) {
    photongate::products::GroundParams g;
    g.cell_size = 1.0, g.max_window_size = 30.0, g.slope = 0.5, g.initial_distance = 0.3,
    g.max_distance = 3.0;
    size_t ground = 0;
    for (auto _ : state) {
        const auto f = photongate::products::classify_ground(points(), g);
        ground = 0;
        for (auto v : f) ground += v;
    }
    state.counters["points"] = double(points().size());
    state.counters["ground"] = double(ground);
    state.counters["points_per_s"] =
        benchmark::Counter(double(points().size()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_DensityNoiseFilter(benchmark::State& state) {
    for (auto _ : state)
        benchmark::DoNotOptimize(photongate::products::density_filter_keep(points(), 2.0, 3));
    state.counters["points_per_s"] =
        benchmark::Counter(double(points().size()), benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_GroundApproximatePmf)
    ->Unit(benchmark::kSecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true)
    ->UseRealTime();
BENCHMARK(BM_DensityNoiseFilter)
    ->Unit(benchmark::kSecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true)
    ->UseRealTime();
BENCHMARK_MAIN();
