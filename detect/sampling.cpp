#include "detect/sampling.h"

#include <array>
#include <cmath>

#include "sim/core/check.h"

namespace photongate::detect {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLogFactorialTable = 16;  // log k! tabulated below this, Stirling's series above
constexpr double kMaxPoissonMean = 0x1.0p62;

class StdNormalZiggurat {
  public:
    StdNormalZiggurat() {
        constexpr double r = 3.442619855899, v = 9.91256303526217e-3;  // 128-layer constants
        x_[0] = v / density(r);  // base layer: rectangle [0, r] × [0, f(r)] plus the tail, area v
        x_[1] = r;
        for (int i = 1; i < kLayers - 1; ++i)
            x_[i + 1] = std::sqrt(-2 * std::log(v / x_[i] + density(x_[i])));
        x_[kLayers] = 0;
        for (int i = 0; i <= kLayers; ++i) f_[i] = density(x_[i]);
        for (int i = 0; i < kLayers; ++i) inner_[i] = x_[i + 1] / x_[i];
    }
    double operator()(Rng& rng) const {
        for (;;) {
            const uint32_t w = rng.next_u32();
            const int i = int(w & (kLayers - 1));
            const double u = (double(w >> 7) + 0.5) * 0x1.0p-24 - 1.0;  // (−1, 1), symmetric
            const double x = u * x_[i];
            if (std::abs(u) < inner_[i]) return x;
            if (i == 0) return u < 0 ? -tail(rng) : tail(rng);
            if (f_[i] + rng.uniform() * (f_[i + 1] - f_[i]) < density(x)) return x;
        }
    }

  private:
    static constexpr int kLayers = 128;
    static double density(double x) { return std::exp(-0.5 * x * x); }
    double tail(Rng& rng) const {
        const double r = x_[1];
        for (;;) {
            const double a = -std::log(rng.uniform_open0()) / r;
            const double b = -std::log(rng.uniform_open0());
            if (2 * b >= a * a) return r + a;
        }
    }
    double x_[kLayers + 1], f_[kLayers + 1], inner_[kLayers];
};
const StdNormalZiggurat kStdNormal;

struct LogFactorials {
    LogFactorials() {
        v[0] = 0;
        for (int k = 1; k < kLogFactorialTable; ++k)
            v[size_t(k)] = v[size_t(k - 1)] + std::log(double(k));
    }
    std::array<double, kLogFactorialTable> v;
};
const LogFactorials kLogFactorials;

// log P(N = k) for N ~ Poisson(λ), k ≥ 0.
double log_poisson_pmf(int64_t k, double lambda, double log_lambda) {
    if (k < kLogFactorialTable)
        return -lambda + double(k) * log_lambda - kLogFactorials.v[size_t(k)];
    // log k! = k log k − k + ½ log(2πk) + c(k), c(k) = 1/(12k) − 1/(360k³) + 1/(1260k⁵) − …
    const double kd = double(k), inv = 1 / kd, inv2 = inv * inv;
    const double c = inv * (1.0 / 12 - inv2 * (1.0 / 360 - inv2 / 1260));
    const double d = kd - lambda;
    return d - kd * std::log1p(d / lambda) - 0.5 * std::log(2 * kPi * kd) - c;
}

// Sequential inversion from count k0 (term0 = its unnormalised probability): the first k whose
// cumulative sum of Poisson terms exceeds u.
int64_t invert_poisson_terms(double u, double mean, int64_t k0, double term0) {
    double term = term0, cum = term;
    int64_t k = k0;
    while (u >= cum && term > 0) {
        term *= mean / double(++k);
        cum += term;
    }
    return k;
}

int64_t poisson_inversion(Rng& rng, double mean) { return invert_poisson_terms(rng.uniform(), mean, 0, std::exp(-mean)); }

// PTRS (Hörmann 1993), as in NumPy's random_poisson_ptrs; mean ≥ 10.
int64_t poisson_ptrs(Rng& rng, double mean) {
    const double b = 0.931 + 2.53 * std::sqrt(mean);
    const double a = -0.059 + 0.02483 * b;
    const double vr = 0.9277 - 3.6224 / (b - 2);
    double loglam = 0, log_inv_alpha = 0;  // only the slow path (~10% of draws) needs them
    bool logs = false;
    for (;;) {
        const double u = rng.uniform() - 0.5;
        const double v = rng.uniform();
        const double us = 0.5 - std::abs(u);
        if (!(us > 0)) continue;  // u = −0.5: probability 2^-53, outside the hat's support
        const double kd = std::floor((2 * a / us + b) * u + mean + 0.43);
        if (us >= 0.07 && v <= vr) return int64_t(kd);
        if (kd < 0 || kd >= 0x1.0p63 || (us < 0.013 && v > us)) continue;
        const int64_t k = int64_t(kd);
        if (!logs) {
            loglam = std::log(mean);
            log_inv_alpha = std::log(1.1239 + 1.1328 / (b - 3.4));
            logs = true;
        }
        if (std::log(v) + log_inv_alpha - std::log(a / (us * us) + b) <=
            log_poisson_pmf(k, mean, loglam))
            return k;
    }
}

}  // namespace

double std_normal(Rng& rng) {
    return kStdNormal(rng);
}

void add_normal_noise(Rng& rng, double sigma, std::span<double> x) {
    for (double& v : x) v += sigma * kStdNormal(rng);
}

int64_t poisson(Rng& rng, double mean) {
    PG_DCHECK(mean >= 0 && mean < kMaxPoissonMean);
    if (!(mean > 0)) return 0;
    return mean < kPoissonRejectionMinMean ? poisson_inversion(rng, mean) : poisson_ptrs(rng, mean);
}

int64_t zero_truncated_poisson(Rng& rng, double mean) {
    PG_DCHECK(mean > 0);
    if (mean >= 1) {
        for (;;)
            if (const int64_t n = poisson(rng, mean); n > 0) return n;
    }
    // P(N = n | N ≥ 1) = e^−λ λⁿ / (n! (1 − e^−λ)): invert u·(1 − e^−λ) on the unnormalised terms.
    return invert_poisson_terms(rng.uniform() * -std::expm1(-mean), mean, 1, mean * std::exp(-mean));
}

double gamma(Rng& rng, double shape) {
    PG_DCHECK(shape > 0);
    if (shape < 1) {
        const double boost = std::pow(rng.uniform_open0(), 1 / shape);
        return gamma(rng, shape + 1) * boost;
    }
    const double d = shape - 1.0 / 3, c = 1 / std::sqrt(9 * d);
    for (;;) {
        double x, v;
        do {
            x = kStdNormal(rng);
            v = 1 + c * x;
        } while (v <= 0);
        v = v * v * v;
        const double u = rng.uniform();
        const double x2 = x * x;
        if (u < 1 - 0.0331 * x2 * x2) return d * v;
        if (std::log(u) < 0.5 * x2 + d * (1 - v + std::log(v))) return d * v;
    }
}

}  // namespace photongate::detect
