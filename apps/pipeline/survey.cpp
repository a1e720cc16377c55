#include "apps/pipeline/survey.h"

#include <chrono>
#include <optional>

#include "detect/detect_records.h"
#include "detect/detect_stage.h"
#include "sim/core/error.h"

namespace photongate::app {
namespace {

using clock_type = std::chrono::steady_clock;

// Detects each simulated pulse on the worker that simulated it (process, in parallel) and keeps
// the results in an in-memory detections container, in pulse order (consume).
class DetectSink final : public sim::PulseSink {
  public:
    DetectSink(const detect::DetectorConfig& cfg, std::string detector_json)
        : cfg_(cfg), detector_json_(std::move(detector_json)) {}

    void begin(const sim::CubeHeader& h, const std::vector<glm::dvec3>& los_rx,
               size_t slots) override {
        detector_.emplace(cfg_, h);
        pulses_.resize(slots);
        thread_s_.assign(slots, 0.0);
        detections_.emplace(h, detect::mode_name(cfg_), detector_json_, los_rx,
                            detector_->calibration());
        detections_->reserve(h.n_pulses);
    }
    void process(size_t slot, const sim::PulseOutput& o) override {
        const auto t0 = clock_type::now();
        detect::PulseDetector::Pulse& p = pulses_[slot];
        p.record = o.record;
        // The simulator's spans, with the per-pulse value offsets a cube reader would give.
        sim::PulseSpans& s = p.spans;
        s.row = o.spans.row, s.col = o.spans.col, s.first_bin = o.spans.first_bin,
        s.length = o.spans.length;
        s.values = o.spans.values;
        s.offset.resize(s.length.size());
        uint64_t off = 0;
        for (size_t i = 0; i < s.length.size(); ++i) s.offset[i] = off, off += s.length[i];
        p.background = o.background_rate_hz;
        detector_->detect(p);
        thread_s_[slot] += std::chrono::duration<double>(clock_type::now() - t0).count();
    }
    void consume(size_t slot, const sim::PulseOutput&) override {
        const detect::PulseDetector::Pulse& p = pulses_[slot];
        detections_->append(p.record, p.detections, p.background, p.with_signal, p.detected);
    }
    void finish() override {}

    const detect::DetectionsReader& detections() const { return *detections_; }
    double thread_seconds() const {
        double t = 0;
        for (double x : thread_s_) t += x;
        return t;
    }

  private:
    const detect::DetectorConfig& cfg_;
    std::string detector_json_;
    std::optional<detect::PulseDetector> detector_;
    std::vector<detect::PulseDetector::Pulse> pulses_;
    std::vector<double> thread_s_;
    std::optional<detect::DetectionsReader> detections_;
};

}  // namespace

SurveyStats run_survey(const sim::SimConfig& sim_cfg, const std::string& scene_json,
                       const detect::DetectorConfig& det_cfg, const std::string& detector_json,
                       products::PointsOptions points, int threads, Progress& progress) {
    if (const auto* g = std::get_if<detect::GeigerConfig>(&det_cfg); g && g->accumulate_pulses > 0)
        throw ConfigError("detector.accumulate_pulses = " + std::to_string(g->accumulate_pulses) +
                          ": accumulation histograms live in a detections file; use photongate run "
                          "(or simulate + detect)");
    if (const auto* l = std::get_if<detect::LinearConfig>(&det_cfg); l && l->waveform_output)
        throw ConfigError(
            "detector.waveform_output = true: waveforms live in a detections file; use photongate "
            "run "
            "(or simulate + detect)");
    const auto t0 = clock_type::now();
    SurveyStats st;
    DetectSink sink(det_cfg, detector_json);
    st.simulate = sim::simulate_into(sim_cfg, scene_json, threads, progress, sink);
    st.simulate_detect_wall_s = std::chrono::duration<double>(clock_type::now() - t0).count();
    st.detections = sink.detections().detections().size();
    st.detect_thread_s = sink.thread_seconds();
    points.in_memory = &sink.detections();
    Progress none("points", "detections", 0, false);
    st.points = products::run_points(points, none);
    st.wall_s = std::chrono::duration<double>(clock_type::now() - t0).count();
    return st;
}

}  // namespace photongate::app
