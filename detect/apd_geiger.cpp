#include "detect/apd_geiger.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "sim/core/rng.h"
#include "sim/core/sampling.h"
#include "sim/core/units.h"

namespace photongate::detect {
namespace {

constexpr double kNever = std::numeric_limits<double>::infinity();

// One pixel's rate as a function of time after emission: λ0 outside the signal span, λ0 plus
// η·f·s_k/Δ inside it, zero before arming and after the gate.
struct PixelRate {
    const PixelInput* in = nullptr;
    double lambda0 = 0.0, eta = 0.0, dark = 0.0;
    double t_arm = 0.0, t_end = 0.0, span_t0 = 0.0;

    bool idle() const {
        if (lambda0 > 0) return false;
        for (float s : in->signal_photons)
            if (s > 0) return false;
        return true;
    }
    // Rate inside span bin k.
    double in_bin(size_t k) const {
        return lambda0 + eta * double(in->signal_photons[k]) / in->bin_s;
    }

    // First event of the process at or after t (Exp(1) hazard walk), or kNever. Segments are
    // walked by index (before the span, each span bin, after the span), so rounding of t at a
    // bin edge can never give a bin the neighbour's rate.
    double next_event(double t, Rng& rng) const {
        t = std::max(t, t_arm);
        if (t >= t_end) return kNever;
        double e = -std::log(rng.uniform_open0());
        const size_t len = in->signal_photons.size();
        // Consumes [t, seg_end) at `rate`; true when the event falls inside.
        auto consume = [&](double seg_end, double rate, double& hit) {
            seg_end = std::min(seg_end, t_end);
            if (seg_end <= t) return false;
            const double h = rate * (seg_end - t);
            if (e <= h) {
                hit = t + e / rate;
                return true;
            }
            e -= h;
            t = seg_end;
            return false;
        };
        double hit = kNever;
        if (len == 0) {
            consume(t_end, lambda0, hit);
            return hit;
        }
        if (t < span_t0 && consume(span_t0, lambda0, hit)) return hit;
        size_t k = t <= span_t0 ? 0 : size_t((t - span_t0) / in->bin_s);
        for (; k < len && t < t_end; ++k)
            if (consume(span_t0 + double(k + 1) * in->bin_s, in_bin(k), hit)) return hit;
        if (t < t_end) consume(t_end, lambda0, hit);
        return hit;
    }

    // Label of a primary event at t from the shares of the rate.
    Label label_at(double t, Rng& rng) const {
        double signal = 0.0;
        const size_t len = in->signal_photons.size();
        if (len > 0 && t >= span_t0) {
            const size_t k = size_t((t - span_t0) / in->bin_s);
            if (k < len) signal = eta * double(in->signal_photons[k]) / in->bin_s;
        }
        const double background = eta * in->background_hz;
        const double u = rng.uniform() * (signal + background + dark);
        if (u < signal) return Label::kSignal;
        if (u < signal + background) return Label::kBackground;
        return Label::kDark;
    }
};

enum class EventKind : uint8_t { kPrimary, kCrosstalk, kAfterpulse };

struct Event {
    double t;
    uint32_t pixel;
    EventKind kind;
    bool operator>(const Event& o) const {
        if (t != o.t) return t > o.t;
        if (pixel != o.pixel) return pixel > o.pixel;
        return kind > o.kind;
    }
};

}  // namespace

struct GeigerScratch::Buffers {
    std::vector<PixelRate> rate;
    std::vector<Rng> rng;
    std::vector<double> ready;
    std::vector<Event> events;  // a min-heap on (t, pixel, kind), as std::priority_queue keeps it
};

GeigerScratch::GeigerScratch() : b_(std::make_unique<Buffers>()) {}
GeigerScratch::~GeigerScratch() = default;
GeigerScratch::GeigerScratch(GeigerScratch&&) noexcept = default;
GeigerScratch& GeigerScratch::operator=(GeigerScratch&&) noexcept = default;

void GeigerStats::merge(const GeigerStats& o) {
    fires += o.fires;
    for (int i = 0; i < kLabelCount; ++i) by_label[i] += o.by_label[i];
}

void GeigerApd::detect_pulse(std::span<const PixelInput> pixels, std::vector<Detection>& out,
                             GeigerStats& stats) const {
    GeigerScratch scratch;
    detect_pulse(pixels, out, stats, scratch);
}

void GeigerApd::detect_pulse(std::span<const PixelInput> pixels, std::vector<Detection>& out,
                             GeigerStats& stats, GeigerScratch& scratch) const {
    const size_t first_out = out.size();
    const double eta = c_.pde * c_.fill_factor;
    if (c_.expected_value) {
        // Noiseless pass-through: one record per bin holding its expected primary events.
        for (const PixelInput& in : pixels)
            for (size_t k = 0; k < in.signal_photons.size(); ++k) {
                const double m = eta * in.signal_photons[k];
                if (m <= 0) continue;
                out.push_back({in.pulse, in.row, in.col,
                               in.gate_start_s + (in.first_bin + k + 0.5) * in.bin_s, float(m), 1,
                               1, Label::kSignal});
            }
        return;
    }
    const size_t n = pixels.size();
    GeigerScratch::Buffers& b = scratch.buffers();
    std::vector<PixelRate>& rate = b.rate;
    rate.assign(n, PixelRate{});
    std::vector<Rng>& rng = b.rng;
    rng.clear();
    rng.reserve(n);
    std::vector<double>& ready = b.ready;
    ready.assign(n, 0.0);
    // The event queue: push/pop on a heap exactly as std::priority_queue<Event, vector,
    // greater> does, in a buffer that outlives the pulse.
    std::vector<Event>& heap = b.events;
    heap.clear();
    const std::greater<Event> later;
    auto push = [&](const Event& e) {
        heap.push_back(e);
        std::push_heap(heap.begin(), heap.end(), later);
    };
    for (size_t p = 0; p < n; ++p) {
        const PixelInput& in = pixels[p];
        PixelRate& r = rate[p];
        r.in = &in;
        r.eta = eta;
        r.dark = c_.dark_count_rate_hz;
        r.lambda0 = eta * in.background_hz + c_.dark_count_rate_hz;
        r.t_arm = in.gate_start_s + c_.arming_delay_s;
        r.t_end = in.gate_start_s + in.n_bins * in.bin_s;
        r.span_t0 = in.gate_start_s + in.first_bin * in.bin_s;
        rng.emplace_back(c_.seed, in.pulse, RngStream::kDetector, p);
        ready[p] = r.t_arm;
        if (r.idle()) continue;
        const double t = r.next_event(r.t_arm, rng[p]);
        if (t < r.t_end) push({t, uint32_t(p), EventKind::kPrimary});
    }
    while (!heap.empty()) {
        const Event ev = heap.front();
        std::pop_heap(heap.begin(), heap.end(), later);
        heap.pop_back();
        const uint32_t p = ev.pixel;
        PixelRate& r = rate[p];
        if (ev.t >= r.t_end) continue;
        if (ev.t < ready[p]) {
            // Dead (a crosstalk fire came first): a primary is redrawn from the re-arming time,
            // an induced avalanche is lost.
            if (ev.kind == EventKind::kPrimary) {
                const double t = r.next_event(ready[p], rng[p]);
                if (t < r.t_end) push({t, p, EventKind::kPrimary});
            }
            continue;
        }
        Rng& g = rng[p];
        const Label label = ev.kind == EventKind::kPrimary     ? r.label_at(ev.t, g)
                            : ev.kind == EventKind::kCrosstalk ? Label::kCrosstalk
                                                               : Label::kAfterpulse;
        double t_report = ev.t;
        if (c_.jitter_s > 0) {
            const double u1 = g.uniform_open0();
            const double u2 = g.uniform();
            const NormalPolar n = box_muller(u1, u2);
            t_report += c_.jitter_s * n.radius * std::cos(n.angle);
        }
        const PixelInput& in = pixels[p];
        out.push_back({in.pulse, in.row, in.col, t_report, 1.0f, 1, 1, label});
        ++stats.fires;
        ++stats.by_label[int(label)];
        ready[p] = ev.t + c_.dead_time_s;
        if (ev.kind == EventKind::kPrimary) {
            const double t = r.next_event(ready[p], g);
            if (t < r.t_end) push({t, p, EventKind::kPrimary});
        }
        if (c_.crosstalk_probability > 0) {
            const uint32_t row = p / cols_, col = p % cols_;
            const int64_t nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
            for (const auto& d : nb) {
                const int64_t rr = int64_t(row) + d[0], cc = int64_t(col) + d[1];
                if (rr < 0 || cc < 0 || rr >= rows_ || cc >= cols_) continue;
                if (g.uniform() < c_.crosstalk_probability)
                    push({ev.t, uint32_t(rr * cols_ + cc), EventKind::kCrosstalk});
            }
        }
        if (c_.afterpulse_probability > 0 && g.uniform() < c_.afterpulse_probability) {
            const double t = ready[p] - c_.afterpulse_delay_s * std::log(g.uniform_open0());
            if (t < r.t_end) push({t, p, EventKind::kAfterpulse});
        }
    }
    // Pixel order, then time order; number the returns of each pixel.
    std::sort(out.begin() + first_out, out.end(), [&](const Detection& a, const Detection& b) {
        if (a.row != b.row) return a.row < b.row;
        if (a.col != b.col) return a.col < b.col;
        return a.time_s < b.time_s;
    });
    for (size_t i = first_out; i < out.size();) {
        size_t j = i;
        while (j < out.size() && out[j].row == out[i].row && out[j].col == out[i].col) ++j;
        const size_t count = j - i;
        for (size_t k = i; k < j; ++k) {
            out[k].return_number = uint8_t(std::min<size_t>(255, k - i + 1));
            out[k].return_count = uint8_t(std::min<size_t>(255, count));
        }
        i = j;
    }
}

}  // namespace photongate::detect
