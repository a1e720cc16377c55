#include "products/denoise_auto.h"

#include <algorithm>
#include <cmath>

#include "products/point_cloud.h"
#include "sim/core/error.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

constexpr int kDensityNeighbors = 8;     // d8: the neighbour whose distance gives σ
constexpr size_t kSurfaceSample = 2000;  // points sampled for the radius scan
constexpr size_t kNoiseSample = 4000;    // model noise points for the predicted survival
constexpr int kRadiusSteps = 21;         // grid 0.5·median d8 × 1.2^j

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}

}  // namespace

double poisson_tail(double mu, int k) {
    if (k <= 0) return 1.0;
    if (mu <= 0) return 0.0;
    const double log_mu = std::log(mu);
    auto term = [&](int j) { return std::exp(-mu + j * log_mu - std::lgamma(j + 1.0)); };
    if (mu < k) {
        // Terms from k up fall at least geometrically (ratio μ/(j + 1) < 1).
        double sum = 0, t = term(k);
        for (int j = k; t > 1e-18 * sum || j == k; ++j) {
            sum += t;
            t *= mu / (j + 1);
            if (j > k + 100000) break;
        }
        return std::min(1.0, sum);
    }
    double below = 0;
    for (int j = 0; j < k; ++j) below += term(j);
    return std::max(0.0, 1.0 - below);
}

double noise_survival(double mu, const Partners& partners, int k) {
    if (k <= 0) return 1.0;
    const PartnerDistribution& q = partners.own;
    const PartnerDistribution& h = partners.neighbour;
    if (q[0] == 1.0 && h[0] == 1.0) return poisson_tail(mu, k);
    // Each of the Poisson(μ) noise neighbours brings its own partners (same distribution): the
    // neighbour count is compound Poisson with severity 1 + C (Panjer's recursion), plus C own.
    std::vector<double> g(size_t(k), 0.0);
    g[0] = std::exp(-mu);
    for (int n = 1; n < k; ++n) {
        double acc = 0;
        for (int m = 1; m <= std::min(n, kPartnerBins); ++m) acc += m * h[m - 1] * g[n - m];
        g[n] = mu / n * acc;
    }
    double below = 0;
    for (int n = 0; n < k; ++n)
        for (int c = 0; c <= std::min(n, kPartnerBins - 1); ++c) below += q[c] * g[n - c];
    return std::clamp(1.0 - below, 0.0, 1.0);
}

int min_neighbors_for(double mu, const Partners& q, double target) {
    if (!(target > 0 && target <= 0.5))
        throw Error("internal error: noise survival target outside (0, 0.5]");
    int k = std::max(1, int(std::floor(mu)));  // S ≥ ~1/2 below the mean, so the minimum is above
    while (k > 1 && noise_survival(mu, q, k - 1) <= target) --k;
    while (noise_survival(mu, q, k) > target) ++k;
    return k;
}

AutoDenoiseResult auto_denoise(const std::vector<glm::dvec3>& p,
                               const std::vector<NoiseOrigin>& origin, const NoiseModelInputs& in,
                               const AutoDenoiseParams& par) {
    if (origin.size() != p.size())
        throw Error("internal error: auto_denoise needs one origin per point");
    AutoDenoiseResult res;
    const size_t n = p.size();
    if (n == 0) return res;

    // Local surface density from the 8th-neighbour distance of a sample of points.
    const size_t stride = std::max<size_t>(1, n / kSurfaceSample);
    std::vector<size_t> sample;
    std::vector<glm::dvec3> sample_p;
    for (size_t i = 0; i < n; i += stride) sample.push_back(i), sample_p.push_back(p[i]);
    const std::vector<double> d8 = kth_nearest_distance(p, sample_p, kDensityNeighbors + 1);
    std::vector<double> finite;
    for (double d : d8)
        if (std::isfinite(d) && d > 0) finite.push_back(d);
    const double d_med = finite.empty() ? 1.0 : median(finite);
    std::vector<double> radii;
    for (int j = 0; j < kRadiusSteps; ++j) radii.push_back(0.5 * d_med * std::pow(1.2, j));

    NoiseModelInputs scan_in = in;
    scan_in.max_radius_m = std::max(radii.back(), d_med);
    {
        const GeigerNoiseModel scan(scan_in);
        struct Surface {
            size_t i;
            double sigma;
        };
        std::vector<Surface> surface;
        std::vector<double> sigmas;
        for (size_t s = 0; s < sample.size(); ++s) {
            const double d = d8[s];
            if (!std::isfinite(d) || d <= 0 || d > scan.max_radius_m()) continue;
            if (scan.expected_in_sphere(p[sample[s]], d, &origin[sample[s]]) >
                0.25 * kDensityNeighbors)
                continue;
            surface.push_back({sample[s], kDensityNeighbors / (kPi * d * d)});
            sigmas.push_back(surface.back().sigma);
        }
        res.surface_sample = surface.size();
        res.surface_density_per_m2 = median(sigmas);
        double best_keep = -1, best_r = d_med;
        bool reached = false;
        for (double r : radii) {
            double keep = 0;
            for (const auto& s : surface) {
                const double mu = scan.expected_in_sphere(p[s.i], r, &origin[s.i]);
                const Partners q = scan.partners(origin[s.i], p[s.i], r);
                keep += poisson_tail(s.sigma * kPi * r * r + mu,
                                     min_neighbors_for(mu, q, par.target_survival));
            }
            keep = surface.empty() ? 0.0 : keep / double(surface.size());
            res.radius_scan.push_back({r, keep});
            if (keep > best_keep) best_keep = keep, best_r = r;
            if (!reached && keep >= par.signal_keep) {
                reached = true, res.radius_m = r, res.predicted_signal_keep = keep;
                break;
            }
        }
        if (!reached) res.radius_m = best_r, res.predicted_signal_keep = std::max(0.0, best_keep);
    }

    // The filter at the chosen radius.
    NoiseModelInputs final_in = in;
    final_in.max_radius_m = res.radius_m;
    const GeigerNoiseModel model(final_in);
    res.expected_noise_points = model.expected_total();
    const std::vector<uint32_t> count = count_within(p, p, res.radius_m);
    res.keep.resize(n), res.min_neighbors.resize(n), res.expected_noise.resize(n),
        res.noise_survival.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double mu = model.expected_in_sphere(p[i], res.radius_m, &origin[i]);
        const Partners q = model.partners(origin[i], p[i], res.radius_m);
        const int k = min_neighbors_for(mu, q, par.target_survival);
        res.expected_noise[i] = mu, res.min_neighbors[i] = k,
        res.noise_survival[i] = noise_survival(mu, q, k);
        res.keep[i] = count[i] >= uint32_t(k) + 1;  // count includes the point itself
    }
    // Label-free prediction: the survival of noise drawn from the model's own intensity.
    const auto noise = model.sample(kNoiseSample, par.seed);
    double s = 0;
    for (const auto& x : noise) {
        const double mu = model.expected_in_sphere(x.p_enu, res.radius_m, &x.origin);
        const Partners q = model.partners(x.origin, x.p_enu, res.radius_m);
        s += noise_survival(mu, q, min_neighbors_for(mu, q, par.target_survival));
    }
    res.noise_sample = noise.size();
    res.predicted_noise_survival = noise.empty() ? 0.0 : s / double(noise.size());
    return res;
}

}  // namespace photongate::products
