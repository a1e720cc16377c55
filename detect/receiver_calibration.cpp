#include "detect/receiver_calibration.h"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "detect/apd_linear.h"
#include "sim/core/error.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate::detect {
namespace {

constexpr int kT0Phases = 256;    // sub-sample phases the T0 pick-off is averaged over
constexpr int kWalkEntries = 64;  // at most this many table entries
constexpr uint32_t kMinShotsPerEntry = 64;
constexpr double kPickoffThresholds = 1000;   // T0 amplitude without an ADC, in thresholds
constexpr double kBrightestWithoutAdc = 1e7;  // without an ADC: up to 1e7 thresholds
constexpr double kBrightestOverFullScale =
    16;                                // walk shots reach 16× the ADC's full scale (clipped)
constexpr double kNearThreshold = 20;  // half the walk shots lie below this many thresholds
constexpr uint64_t kCalibrationSeedSalt = 0xCA1B4A7E5EEDull;

struct Shot {
    double amplitude = 0.0, dt_s = 0.0;  // measured amplitude; time − true arrival
    double width_s = 0.0;                // time over threshold
};

// One walk-table entry from its shots (sorted by amplitude): means, spreads, and the least-
// squares slope of the timing error on the time over threshold. A slope within 3 standard
// errors of 0 is 0: the width term is applied only where the shots show it.
struct Entry {
    double amplitude = 0, dt_s = 0, dt_sigma_s = 0, width_s = 0, width_sigma_s = 0, slope = 0;
    uint32_t shots = 0;
};
Entry entry_of(std::span<const Shot> s) {
    Entry e;
    const double n = double(s.size());
    for (const Shot& x : s) e.amplitude += x.amplitude, e.dt_s += x.dt_s, e.width_s += x.width_s;
    e.amplitude /= n, e.dt_s /= n, e.width_s /= n;
    double vt = 0, vw = 0, cov = 0;
    for (const Shot& x : s) {
        const double dt = x.dt_s - e.dt_s, dw = x.width_s - e.width_s;
        vt += dt * dt, vw += dw * dw, cov += dt * dw;
    }
    vt /= n, vw /= n, cov /= n;
    e.dt_sigma_s = std::sqrt(vt), e.width_sigma_s = std::sqrt(vw);
    if (vw > 0 && n > 2) {
        const double slope = cov / vw;
        const double se = std::sqrt(std::max(0.0, vt - slope * cov) / ((n - 2) * vw));
        if (std::abs(slope) > 3 * se) e.slope = slope;
    }
    e.shots = uint32_t(s.size());
    return e;
}
constexpr int kTrueAmplitudeBins = 48;  // the by-true-amplitude table
constexpr double kMinDetectedForResidual = 16;

// A flat calibration target at normal incidence: the emitted pulse, scaled to `photons`, arriving
// tau_s after the gate opens, integrated over the gate's bins (as the simulator bins a return).
void target_return(const EmittedPulse& pulse, double photons, double tau_s, double bin_s,
                   uint32_t n_bins, std::vector<float>& bins) {
    bins.assign(n_bins, 0.0f);
    const int64_t k_begin =
        std::max<int64_t>(0, int64_t(std::floor((tau_s + pulse.lo_s()) / bin_s)));
    const int64_t k_end =
        std::min<int64_t>(n_bins, int64_t(std::ceil((tau_s + pulse.hi_s()) / bin_s)) + 1);
    size_t hint_hi = 0, hint_lo = 0;  // both arguments increase with k: table sweeps
    for (int64_t k = k_begin; k < k_end; ++k) {
        const double a = double(k) * bin_s - tau_s;
        bins[size_t(k)] = float(photons * (pulse.cdf(a + bin_s, hint_hi) - pulse.cdf(a, hint_lo)));
    }
}

// The calibration gate and where returns land in it.
struct CalibrationGate {
    double bin_s = 0.0;
    uint32_t n_bins = 0;
    double arrival_s = 0.0;     // earliest true arrival after the gate opens
    double phase_span_s = 0.0;  // arrivals are uniform over [arrival_s, arrival_s + phase_span_s)
};

CalibrationGate calibration_gate(const LinearConfig& c, const EmittedPulse& pulse, double bin_s) {
    const double sigma_h = c.impulse_response_fwhm_s / kFwhmPerSigma;
    const double margin = 8 * sigma_h + 4 * c.sample_period_s + 2 * bin_s;
    CalibrationGate g;
    g.bin_s = bin_s;
    g.arrival_s = margin - pulse.lo_s();
    g.phase_span_s = 8 * std::max(c.sample_period_s, bin_s);
    const double length_s = g.arrival_s + g.phase_span_s + pulse.hi_s() + margin;
    g.n_bins = uint32_t(std::ceil(length_s / bin_s));
    return g;
}

PixelInput pixel_input(const CalibrationGate& g, uint32_t shot, std::span<const float> bins) {
    PixelInput in;
    in.pulse = shot;
    in.gate_start_s = 0.0;
    in.bin_s = g.bin_s;
    in.n_bins = g.n_bins;
    in.first_bin = 0;
    in.signal_photons = bins;
    return in;
}

// The detection nearest to `expected_s`, or none.
const Detection* nearest(const std::vector<Detection>& found, double expected_s) {
    const Detection* best = nullptr;
    for (const Detection& d : found)
        if (!best || std::abs(d.time_s - expected_s) < std::abs(best->time_s - expected_s))
            best = &d;
    return best;
}

RangeCalibration calibrate_linear(const LinearConfig& cfg, const sim::CubeHeader& h) {
    RangeCalibration cal;
    cal.method = cfg.calibration;
    const EmittedPulse pulse(h);
    const CalibrationGate gate = calibration_gate(cfg, pulse, h.gate_delta_s);

    LinearConfig noiseless = cfg;
    noiseless.expected_value = true;
    noiseless.max_returns = 1;
    const LinearApd ideal(noiseless);
    // Amplitude per photon at the detector: the noiseless peak of a bright return, over phases
    // (without the ADC's range, which the probe would overrun).
    LinearConfig unclipped = noiseless;
    unclipped.adc_bits = 0;
    const LinearApd probe(unclipped);
    std::vector<float> bins;
    std::vector<Detection> found;
    LinearStats stats;
    LinearScratch scratch;
    constexpr double kProbePhotons = 1e6;
    double amp_per_photon = 0;
    for (int j = 0; j < 16; ++j) {
        const double tau = gate.arrival_s + gate.phase_span_s * (j + 0.5) / 16;
        target_return(pulse, kProbePhotons, tau, gate.bin_s, gate.n_bins, bins);
        found.clear();
        probe.detect(pixel_input(gate, 0, bins), found, stats, nullptr, scratch);
        if (!found.empty()) amp_per_photon += double(found.front().amplitude) / kProbePhotons / 16;
    }
    if (!(amp_per_photon > 0))
        throw ConfigError(
            fmt::format("detector.calibration = \"{}\": the receiver gives no signal "
                        "(quantum_efficiency = {}): "
                        "it cannot be calibrated; use \"none\"",
                        calibration_method_name(cfg.calibration), cfg.quantum_efficiency));

    const LinearApd model(cfg);
    const double threshold_e = cfg.threshold_sigma * model.noise_sigma_electrons(0.0);
    const double clip_e = model.clip_electrons();  // 0 without an ADC
    const double floor_e = std::max(threshold_e, amp_per_photon);
    const double pickoff_e = clip_e > 0 ? clip_e / 2 : kPickoffThresholds * floor_e;

    // The noiseless detection of a target return of `amp_e` at arrival phase j of `phases`
    // nearest `t0` after the arrival (none below the threshold), and that arrival.
    auto noiseless_return = [&](double amp_e, int j, int phases, double t0) {
        const double tau = gate.arrival_s + gate.phase_span_s * (j + 0.5) / phases;
        target_return(pulse, amp_e / amp_per_photon, tau, gate.bin_s, gate.n_bins, bins);
        found.clear();
        ideal.detect(pixel_input(gate, 0, bins), found, stats, nullptr, scratch);
        return std::pair{nearest(found, tau + t0), tau};
    };

    // T0: the emitted pulse through the chain at the pick-off amplitude, over sampling phases.
    double t0_sum = 0, t0_sum2 = 0;
    int t0_n = 0;
    for (int j = 0; j < kT0Phases; ++j) {
        if (const auto [d, tau] = noiseless_return(pickoff_e, j, kT0Phases, 0.0); d) {
            const double dt = d->time_s - tau;
            t0_sum += dt, t0_sum2 += dt * dt, ++t0_n;
        }
    }
    if (t0_n == 0) throw Error("internal error: the T0 pick-off gave no detection");
    cal.t0_s = t0_sum / t0_n;
    cal.t0_phase_sigma_s = std::sqrt(std::max(0.0, t0_sum2 / t0_n - cal.t0_s * cal.t0_s));
    if (cfg.calibration == CalibrationMethod::kT0) {
        cal.basis = fmt::format(
            "T0: the emitted pulse ({}, FWHM {:.4g} ns) through the impulse response, digitizer "
            "and {} discriminator, "
            "noiseless, at {:.4g} electrons above baseline, averaged over {} sampling phases",
            h.pulse_shape, h.pulse_fwhm_s * 1e9, discriminator_name(cfg.discriminator), pickoff_e,
            kT0Phases);
        return cal;
    }

    // Walk table: calibration-target shots through the configured (noisy) detector.
    LinearConfig shot_cfg = cfg;
    shot_cfg.seed = cfg.seed ^ kCalibrationSeedSalt;
    shot_cfg.waveform_output = false;
    const LinearApd shooter(shot_cfg);
    const double lo_e = 0.5 * floor_e;
    const double hi_e =
        clip_e > 0 ? kBrightestOverFullScale * clip_e : kBrightestWithoutAdc * floor_e;
    const uint32_t n_shots = cfg.calibration_shots;
    std::vector<Shot> shots(n_shots);
    std::vector<uint8_t> detected(n_shots, 0);
    std::vector<double> true_amp(n_shots, 0.0);
    tbb::parallel_for(
        tbb::blocked_range<uint32_t>(0, n_shots, 256), [&](const tbb::blocked_range<uint32_t>& r) {
            std::vector<float> b;
            std::vector<Detection> f;
            LinearStats s;
            LinearScratch sc;
            for (uint32_t i = r.begin(); i != r.end(); ++i) {
                Rng rng(cfg.seed, i, RngStream::kCalibration, 0);
                // Half the shots near the threshold (up to 20 × its level), where the walk changes
                // fastest and single shots scatter most; half over the whole range.
                const double top_e = (i % 2 == 0) ? std::min(hi_e, kNearThreshold * floor_e) : hi_e;
                const double amp_e = lo_e * std::pow(top_e / lo_e, rng.uniform());
                true_amp[i] = amp_e;
                const double tau = gate.arrival_s + gate.phase_span_s * rng.uniform();
                target_return(pulse, amp_e / amp_per_photon, tau, gate.bin_s, gate.n_bins, b);
                f.clear();
                shooter.detect(pixel_input(gate, i, b), f, s, nullptr, sc);
                const Detection* d = nearest(f, tau + cal.t0_s);
                if (!d || d->label != Label::kSignal) continue;
                shots[i] = {double(d->amplitude), d->time_s - tau, double(d->width_s)};
                detected[i] = 1;
            }
        });
    std::vector<Shot> used;
    for (uint32_t i = 0; i < n_shots; ++i)
        if (detected[i]) used.push_back(shots[i]);
    cal.shots = n_shots;
    cal.shots_detected = used.size();
    if (used.size() < 2 * kMinShotsPerEntry)
        throw ConfigError(fmt::format(
            "detector.calibration_shots = {}: only {} calibration shots were detected, at least {} "
            "are needed; raise it or set detector.calibration to \"t0\"",
            n_shots, used.size(), 2 * kMinShotsPerEntry));
    std::sort(used.begin(), used.end(),
              [](const Shot& a, const Shot& b) { return a.amplitude < b.amplitude; });
    const size_t per_entry =
        std::max<size_t>(kMinShotsPerEntry, (used.size() + kWalkEntries - 1) / kWalkEntries);
    // Entries of equal shot count; one whose mean amplitude would not increase (equal measured
    // amplitudes) joins the one before.
    std::vector<size_t> entry_first;
    std::vector<Entry> entries;
    for (size_t first = 0; first < used.size();) {
        size_t last = std::min(used.size(), first + per_entry);
        if (used.size() - last < per_entry / 2) last = used.size();  // no runt entry at the end
        const Entry e = entry_of(std::span(used).subspan(first, last - first));
        if (!entries.empty() && !(e.amplitude > entries.back().amplitude))
            entries.back() =
                entry_of(std::span(used).subspan(entry_first.back(), last - entry_first.back()));
        else
            entries.push_back(e), entry_first.push_back(first);
        first = last;
    }
    for (const Entry& e : entries) {
        cal.walk_amplitude.push_back(e.amplitude);
        cal.walk_s.push_back(e.dt_s - cal.t0_s);
        cal.walk_sigma_s.push_back(e.dt_sigma_s);
        cal.walk_shots.push_back(e.shots);
        cal.walk_width_s.push_back(e.width_s);
        cal.walk_width_sigma_s.push_back(e.width_sigma_s);
        cal.walk_width_slope.push_back(e.slope);
    }
    // The noiseless target's width against its measured amplitude (clipping included), for the
    // error budget's noiseless returns: 128 log-spaced amplitudes over the shots' range, 8
    // arrival phases each; each entry takes it at its amplitude, linear in log amplitude.
    std::vector<double> ref_amp, ref_width;
    constexpr int kReferenceAmplitudes = 128, kReferencePhases = 8;
    for (int k = 0; k < kReferenceAmplitudes; ++k) {
        const double amp_e = lo_e * std::pow(hi_e / lo_e, (k + 0.5) / kReferenceAmplitudes);
        double a_sum = 0, w_sum = 0;
        int n = 0;
        for (int j = 0; j < kReferencePhases; ++j) {
            const Detection* d = noiseless_return(amp_e, j, kReferencePhases, cal.t0_s).first;
            if (d && std::isfinite(d->width_s)) a_sum += d->amplitude, w_sum += d->width_s, ++n;
        }
        if (n > 0 && (ref_amp.empty() || a_sum / n > ref_amp.back()))
            ref_amp.push_back(a_sum / n), ref_width.push_back(w_sum / n);
    }
    for (size_t k = 0; !ref_amp.empty() && k < cal.walk_amplitude.size(); ++k)
        cal.walk_width_noiseless_s.push_back(
            log_interp(ref_amp, ref_width, cal.walk_amplitude[k], 0.0));
    // Residual after correction, over the calibration shots and over the entries.
    double e_sum = 0;
    for (const Shot& s : used) e_sum += s.dt_s - cal.correction_s(s.amplitude, s.width_s);
    cal.residual_mean_s = e_sum / double(used.size());
    double r2 = 0, wsum = 0;
    for (size_t k = 0, i = 0; k < cal.walk_amplitude.size(); ++k) {
        double e = 0;
        const size_t n = cal.walk_shots[k];
        for (size_t j = 0; j < n; ++j, ++i)
            e += used[i].dt_s - cal.correction_s(used[i].amplitude, used[i].width_s);
        e /= double(n);
        r2 += double(n) * e * e, wsum += double(n);
    }
    cal.residual_rms_s = std::sqrt(r2 / wsum);
    // The same shots by true amplitude (log bins over [lo, hi]): detected fraction and mean
    // residual after correction; a bin with too few detections takes its neighbour's residual.
    std::vector<double> n_all(kTrueAmplitudeBins, 0), n_det(kTrueAmplitudeBins, 0),
        e_sum_b(kTrueAmplitudeBins, 0), e2_sum_b(kTrueAmplitudeBins, 0);
    const double log_lo = std::log(lo_e), log_span = std::log(hi_e / lo_e);
    for (uint32_t i = 0; i < n_shots; ++i) {
        const int b =
            std::clamp(int((std::log(true_amp[i]) - log_lo) / log_span * kTrueAmplitudeBins), 0,
                       kTrueAmplitudeBins - 1);
        n_all[size_t(b)] += 1;
        if (!detected[i]) continue;
        const double e = shots[i].dt_s - cal.correction_s(shots[i].amplitude, shots[i].width_s);
        n_det[size_t(b)] += 1, e_sum_b[size_t(b)] += e, e2_sum_b[size_t(b)] += e * e;
    }
    for (int b = 0; b < kTrueAmplitudeBins; ++b) {
        if (n_all[size_t(b)] < 1) continue;
        cal.true_amplitude.push_back(std::exp(log_lo + log_span * (b + 0.5) / kTrueAmplitudeBins));
        cal.detected_fraction.push_back(n_det[size_t(b)] / n_all[size_t(b)]);
        const double nd = n_det[size_t(b)];
        const bool enough = nd >= kMinDetectedForResidual;
        const double mean = enough ? e_sum_b[size_t(b)] / nd : std::nan("");
        cal.residual_by_true_s.push_back(mean);
        cal.sigma_by_true_s.push_back(
            enough ? std::sqrt(std::max(0.0, e2_sum_b[size_t(b)] / nd - mean * mean))
                   : std::nan(""));
    }
    for (size_t k = 0; k < cal.residual_by_true_s.size();
         ++k)  // fill from the nearest detected bin above
        if (std::isnan(cal.residual_by_true_s[k]))
            for (size_t j = k + 1; j < cal.residual_by_true_s.size(); ++j)
                if (!std::isnan(cal.residual_by_true_s[j])) {
                    cal.residual_by_true_s[k] = cal.residual_by_true_s[j];
                    cal.sigma_by_true_s[k] = cal.sigma_by_true_s[j];
                    break;
                }
    for (size_t k = 0; k < cal.residual_by_true_s.size(); ++k)
        if (std::isnan(cal.residual_by_true_s[k]))
            cal.residual_by_true_s[k] = 0.0, cal.sigma_by_true_s[k] = 0.0;
    cal.basis = fmt::format(
        "T0: the emitted pulse ({}, FWHM {:.4g} ns) through the impulse response, digitizer and {} "
        "discriminator, "
        "noiseless, at {:.4g} electrons above baseline, averaged over {} sampling phases; walk: {} "
        "of {} shots on a "
        "flat dark target at normal incidence through the configured detector, amplitudes "
        "{:.4g}..{:.4g} electrons "
        "(log-uniform, half of them below {:.4g}), arrival phases uniform, {} entries of equal "
        "shot count by measured amplitude, each with the slope of the timing error on the time "
        "over threshold ({} of them non-zero)",
        h.pulse_shape, h.pulse_fwhm_s * 1e9, discriminator_name(cfg.discriminator), pickoff_e,
        kT0Phases, used.size(), n_shots, lo_e, hi_e, std::min(hi_e, kNearThreshold * floor_e),
        cal.walk_amplitude.size(),
        std::count_if(cal.walk_width_slope.begin(), cal.walk_width_slope.end(),
                      [](double b) { return b != 0.0; }));
    return cal;
}

}  // namespace

RangeCalibration calibrate(const DetectorConfig& cfg, const sim::CubeHeader& cube) {
    if (const auto* g = std::get_if<GeigerConfig>(&cfg)) {
        RangeCalibration cal;
        if (g->calibration == CalibrationMethod::kNone) return cal;
        cal.method = CalibrationMethod::kT0;
        cal.t0_s = EmittedPulse(cube).mean_s();
        cal.basis = fmt::format(
            "T0: the energy centroid of the emitted pulse ({}, FWHM {:.4g} ns), the low-flux limit "
            "of the first-fire "
            "time; the first-photon bias at higher flux is not removed here",
            cube.pulse_shape, cube.pulse_fwhm_s * 1e9);
        return cal;
    }
    const auto& l = std::get<LinearConfig>(cfg);
    if (l.calibration == CalibrationMethod::kNone) return RangeCalibration{};
    return calibrate_linear(l, cube);
}

}  // namespace photongate::detect
