#include "sim/capture/pixel_sampling.h"

#include <algorithm>
#include <cmath>

namespace photongate::sim {
namespace {

constexpr double kSqrt2 = 1.4142135623730950488;
constexpr double kSqrt2Pi = 2.5066282746310005024;

// Acklam's rational approximation to Φ⁻¹ (relative error < 1.2e-9), the starting point of the
// Halley step in normal_cdf_inverse().
double acklam(double p) {
    static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                   1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
    static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                   6.680131188771972e+01,  -1.328068155288572e+01};
    static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                   -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
    static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                   3.754408661907416e+00};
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

double normal_pdf(double x) { return std::exp(-0.5 * x * x) / kSqrt2Pi; }

}  // namespace

double normal_cdf(double x) { return 0.5 * std::erfc(-x / kSqrt2); }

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

AxisDensity::AxisDensity(uint32_t pixels, double lo, double step, double centre, double sigma) {
    knots_.resize(size_t(pixels) * (kCells + 1));
    for (uint32_t k = 0; k < pixels; ++k) {
        const double a = lo + k * step, b = lo + (k + 1) * step;
        double* x = &knots_[size_t(k) * (kCells + 1)];
        x[0] = a, x[kCells] = b;
        for (uint32_t c = 1; c < kCells; ++c)
            x[c] = std::clamp(centre + sigma * sample_truncated_normal((a - centre) / sigma, (b - centre) / sigma,
                                                                       double(c) / kCells).x, a, b);
        // Knots must not coincide (a cell of zero width has no density to divide by): far in
        // the tails, where the normal's quantiles crowd at one edge, fall back to uniform.
        bool degenerate = false;
        for (uint32_t c = 0; c < kCells; ++c) degenerate = degenerate || !(x[c + 1] > x[c]);
        if (degenerate)
            for (uint32_t c = 0; c <= kCells; ++c) x[c] = a + (b - a) * double(c) / kCells;
    }
}

}  // namespace photongate::sim
