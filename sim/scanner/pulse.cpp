#include "sim/scanner/pulse.h"

#include <algorithm>
#include <cmath>

namespace photongate::sim {
namespace {

constexpr double kFwhmPerTau = 1.7627471740390861;  // 2 ln(1 + √2)

}  // namespace

PulseProfile::PulseProfile(PulseShape shape) : shape_(std::move(shape)) {
    std::visit(
        [&](const auto& p) {
            using T = std::decay_t<decltype(p)>;
            if constexpr (std::is_same_v<T, GaussianPulse>) {
                // Φ(−8.1) ≈ 3e-16: truncation changes neither the count nor the moments visibly
                lo_ = -8.1 * p.sigma_s, hi_ = 8.1 * p.sigma_s;
                mean_ = 0.0, stddev_ = p.sigma_s, fwhm_ = kFwhmPerSigma * p.sigma_s;
            } else if constexpr (std::is_same_v<T, Sech2Pulse>) {
                // tail (1 − tanh x)/2 ≈ e^{−2x} < 1e-15 for x > 17.3
                lo_ = -17.5 * p.tau_s, hi_ = 17.5 * p.tau_s;
                mean_ = 0.0, stddev_ = p.tau_s * kPi / std::sqrt(12.0),
                fwhm_ = kFwhmPerTau * p.tau_s;
            } else {
                lo_ = p.t_s.front(), hi_ = p.t_s.back();
                // Moments of the piecewise-linear density, integrated segment by segment.
                double m1 = 0, m2 = 0;
                for (size_t i = 0; i + 1 < p.t_s.size(); ++i) {
                    const double a = p.t_s[i], b = p.t_s[i + 1], pa = p.power[i],
                                 pb = p.power[i + 1];
                    const double L = b - a, s = (pb - pa) / L;
                    // ∫ (pa + s(t−a)) t^k dt over [a, b]
                    auto I = [&](int k) {
                        auto F = [&](double t) {
                            const double c0 = pa - s * a;
                            return k == 1 ? c0 * t * t / 2 + s * t * t * t / 3
                                          : c0 * t * t * t / 3 + s * t * t * t * t / 4;
                        };
                        return F(b) - F(a);
                    };
                    m1 += I(1), m2 += I(2);
                }
                mean_ = m1, stddev_ = std::sqrt(std::max(0.0, m2 - m1 * m1));
                // FWHM: the span where the linear interpolant is above half the peak.
                const double half = *std::max_element(p.power.begin(), p.power.end()) / 2;
                // An end sample at or above half maximum bounds the span itself.
                double first = 0, last = 0;
                bool seen = false;
                if (p.power.front() >= half) first = p.t_s.front(), seen = true;
                for (size_t i = 0; i + 1 < p.t_s.size(); ++i) {
                    const double pa = p.power[i], pb = p.power[i + 1];
                    if ((pa - half) * (pb - half) <= 0 && pa != pb) {
                        const double t =
                            p.t_s[i] + (half - pa) / (pb - pa) * (p.t_s[i + 1] - p.t_s[i]);
                        if (!seen) first = t, seen = true;
                        last = t;
                    }
                }
                if (p.power.back() >= half) last = p.t_s.back();
                fwhm_ = last - first;
            }
        },
        shape_);
}

void tabulate_pulse_cdf(const PulseProfile& pulse, std::vector<double>& t_s,
                        std::vector<double>& cdf) {
    constexpr double kTail = 1e-12;
    // The first time the cdf reaches `level`, by bisection over the support (the cdf is monotone).
    auto time_at = [&](double level) {
        double lo = pulse.support_lo_s(), hi = pulse.support_hi_s();
        for (int i = 0; i < 200 && hi - lo > 1e-18; ++i) {
            const double mid = 0.5 * (lo + hi);
            (pulse.cdf(mid) < level ? lo : hi) = mid;
        }
        return 0.5 * (lo + hi);
    };
    const double a = time_at(kTail), b = time_at(1 - kTail);
    t_s.resize(kPulseCdfSamples);
    cdf.resize(kPulseCdfSamples);
    for (int i = 0; i < kPulseCdfSamples; ++i) {
        t_s[size_t(i)] = a + (b - a) * double(i) / (kPulseCdfSamples - 1);
        cdf[size_t(i)] = pulse.cdf(t_s[size_t(i)]);
    }
    cdf.front() = 0.0, cdf.back() = 1.0;
}

double PulseProfile::cdf(double t) const {
    return std::visit(
        [&](const auto& p) -> double {
            using T = std::decay_t<decltype(p)>;
            if constexpr (std::is_same_v<T, GaussianPulse>) {
                return 0.5 * std::erfc(-t / (p.sigma_s * std::sqrt(2.0)));
            } else if constexpr (std::is_same_v<T, Sech2Pulse>) {
                return 0.5 * (1.0 + std::tanh(t / p.tau_s));
            } else {
                if (t <= p.t_s.front()) return 0.0;
                if (t >= p.t_s.back()) return 1.0;
                const size_t i =
                    size_t(std::upper_bound(p.t_s.begin(), p.t_s.end(), t) - p.t_s.begin()) - 1;
                const double a = p.t_s[i], L = p.t_s[i + 1] - a, x = t - a;
                const double pa = p.power[i], pb = p.power[i + 1];
                return p.cdf[i] + pa * x + (pb - pa) * x * x / (2 * L);
            }
        },
        shape_);
}

const char* PulseProfile::name() const {
    switch (shape_.index()) {
        case 0:
            return "gaussian";
        case 1:
            return "sech2";
        default:
            return "table";
    }
}

PulseProfile read_pulse_profile(ConfigReader& s) {
    const std::string shape =
        s.choice("pulse_shape", "gaussian", {"gaussian", "sech2", "table"}, "temporal pulse shape");
    if (shape == "table") {
        ConfigReader t =
            s.child("pulse_table", "user pulse shape: {\"time_ns\": [...], \"power\": [...]}");
        std::vector<double> ts =
            t.numbers("time_ns", std::nullopt, Range::closed(-1e6, 1e6), 2,
                      "sample times, increasing (any origin: the peak becomes t = 0)");
        std::vector<double> pw = t.numbers("power", std::nullopt, Range::at_least(0.0), 2,
                                           "relative power at each time (any scale)");
        if (pw.size() != ts.size()) t.fail("power", "must have as many entries as time_ns");
        for (size_t i = 1; i < ts.size(); ++i)
            if (!(ts[i] > ts[i - 1])) t.fail("time_ns", "must be strictly increasing");
        const size_t peak = size_t(std::max_element(pw.begin(), pw.end()) - pw.begin());
        if (pw[peak] <= 0) t.fail("power", "must have a positive entry");
        TablePulse p;
        const double t0 = ts[peak];
        double total = 0;
        p.cdf.push_back(0);
        for (size_t i = 0; i + 1 < ts.size(); ++i) {
            total += 0.5 * (pw[i] + pw[i + 1]) * (ts[i + 1] - ts[i]);
            p.cdf.push_back(total);
        }
        for (double& c : p.cdf) c /= total;
        for (double& x : ts) x -= t0;
        for (double& x : pw) x /= total;
        p.t_s = std::move(ts), p.power = std::move(pw);
        return PulseProfile(p);
    }
    const double fwhm = s.seconds("pulse_fwhm_ns", std::nullopt, Range::closed(1e-3, 1e5),
                                  "full width at half maximum of the pulse power")
                            .value();
    if (shape == "gaussian") return PulseProfile(GaussianPulse{fwhm / kFwhmPerSigma});
    return PulseProfile(Sech2Pulse{fwhm / kFwhmPerTau});
}

}  // namespace photongate::sim
