#include "sim/core/sampling.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "sim/core/check.h"

namespace photongate {
namespace {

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

int64_t poisson_inversion(Rng& rng, double mean) {
    return invert_poisson_terms(rng.uniform(), mean, 0, std::exp(-mean));
}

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
    return invert_poisson_terms(rng.uniform() * -std::expm1(-mean), mean, 1,
                                mean * std::exp(-mean));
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

// ---- The normal CDF, its inverse and the truncated normal (the pixel sampling's beam density)
// ----

namespace {

constexpr double kSqrt2 = 1.4142135623730950488;
constexpr double kSqrt2Pi = 2.5066282746310005024;

// Acklam's rational approximation to Φ⁻¹ (relative error < 1.2e-9), the starting point of the
// Halley step in normal_cdf_inverse().
double acklam(double p) {
    static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                   -2.759285104469687e+02, 1.383577518672690e+02,
                                   -3.066479806614716e+01, 2.506628277459239e+00};
    static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                   -1.556989798598866e+02, 6.680131188771972e+01,
                                   -1.328068155288572e+01};
    static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                   -2.400758277161838e+00, -2.549732539343734e+00,
                                   4.374664141464968e+00,  2.938163982698783e+00};
    static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                   2.445134137142996e+00, 3.754408661907416e+00};
    constexpr double p_low = 0.02425;
    auto tail = [&](double q) {
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
               ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    };
    if (p < p_low) return tail(std::sqrt(-2.0 * std::log(p)));
    if (p > 1.0 - p_low) return -tail(std::sqrt(-2.0 * std::log1p(-p)));
    const double q = p - 0.5, r = q * q;
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
           (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

double normal_pdf(double x) {
    return std::exp(-0.5 * x * x) / kSqrt2Pi;
}

}  // namespace

double normal_cdf(double x) {
    return 0.5 * std::erfc(-x / kSqrt2);
}

double normal_cdf_inverse(double p) {
    if (!(p > 0.0)) return -INFINITY;
    if (!(p < 1.0)) return INFINITY;
    double x = acklam(p);
    // Halley step on e = Φ(x) − p; in the upper half e = (1 − p) − Q(x), Q = 1 − Φ the upper
    // tail, which keeps its precision there.
    const double e = p < 0.5 ? normal_cdf(x) - p : (1.0 - p) - 0.5 * std::erfc(x / kSqrt2);
    const double u = e * kSqrt2Pi * std::exp(0.5 * x * x);
    x -= u / (1.0 + 0.5 * x * u);
    return x;
}

TruncatedSample sample_truncated_normal(double a, double b, double xi) {
    if (a > 0.0) {
        // Upper tail: reflect to the lower one, where Φ keeps full relative precision.
        TruncatedSample r = sample_truncated_normal(-b, -a, 1.0 - xi);
        r.x = -r.x;
        return r;
    }
    const double pa = normal_cdf(a), pb = normal_cdf(b), mass = pb - pa;
    if (!(mass > 1e-300) || !(b - a > 0.0)) return {a + xi * (b - a), 1.0 / (b - a)};
    const double x = std::clamp(normal_cdf_inverse(pa + xi * mass), a, b);
    return {x, normal_pdf(x) / mass};
}

}  // namespace photongate
