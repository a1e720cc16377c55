#include "detect/detect_stage.h"

#include <fmt/format.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_pipeline.h>

#include <chrono>
#include <mutex>
#include <optional>
#include <type_traits>

#include "detect/apd_geiger.h"
#include "detect/apd_linear.h"
#include "detect/receiver_calibration.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/journal.h"
#include "sim/core/log.h"
#include "sim/core/slot_pool.h"
#include "sim/core/version.h"

namespace photongate::detect {
namespace {

constexpr size_t kSlotsPerThread = 32;
using Slot = PulseDetector::Pulse;

using Model = std::variant<GeigerApd, LinearApd>;

// A detected pulse in the resume journal (sim/core/journal.h): the record, the pixel, detection,
// background and waveform counts and the two signal counts (u64), the detections, the
// background rates, each waveform's length (u64) and samples.
constexpr char kDetectedFrame[9] = "PGDETEC1";
static_assert(std::is_trivially_copyable_v<Detection>);
constexpr uint64_t kMaxCount = uint64_t(1) << 32;  // detections a pulse

void append_detected_frame(const Slot& s, std::vector<char>& out) {
    const size_t head = begin_frame(out, kDetectedFrame);
    const uint64_t counts[6] = {s.pixels.size(),    s.detections.size(), s.background.size(),
                                s.waveforms.size(), s.with_signal,       s.detected};
    put_bytes(out, &s.record, sizeof s.record);
    put_bytes(out, counts, sizeof counts);
    put_bytes(out, s.detections.data(), s.detections.size() * sizeof(Detection));
    put_bytes(out, s.background.data(), s.background.size() * sizeof(float));
    for (const std::vector<float>& w : s.waveforms) {
        const uint64_t n = w.size();
        put_bytes(out, &n, sizeof n);
        put_bytes(out, w.data(), w.size() * sizeof(float));
    }
    end_frame(out, head);
}

// What the in-order writer needs of a pulse, back into `s`; false when the counts do not add up
// (a pulse has `pixels` pixels, a background rate and at most a waveform for each).
bool decode_detected(const std::vector<char>& payload, uint64_t pixels, Slot& s) {
    PayloadReader in(payload);
    uint64_t counts[6] = {};
    in.get(s.record);
    in.get(counts);
    if (!in.ok() || counts[0] != pixels || counts[1] > kMaxCount || counts[2] != pixels ||
        (counts[3] != 0 && counts[3] != pixels) ||
        in.left() < counts[1] * sizeof(Detection) + counts[2] * sizeof(float) + counts[3] * 8)
        return false;
    s.pixels.resize(counts[0]);
    s.detections.resize(counts[1]);
    in.get(s.detections.data(), counts[1] * sizeof(Detection));
    s.background.resize(counts[2]);
    in.get(s.background.data(), counts[2] * sizeof(float));
    s.waveforms.resize(counts[3]);
    for (std::vector<float>& w : s.waveforms) {
        uint64_t n = 0;
        in.get(n);
        if (!in.ok() || n > in.left() / sizeof(float)) return false;
        w.resize(n);
        in.get(w.data(), n * sizeof(float));
    }
    s.with_signal = counts[4], s.detected = counts[5];
    return in.done();
}

// What a detect journal must match: this build, the detector config and the cube (the file
// itself, and its producer and resolved scene).
JournalKey journal_key(const std::filesystem::path& cube, const sim::CubeHeader& h,
                       const std::string& detector_json, uint64_t pulses) {
    return {build_fingerprint(),
            fmt::format("detector {}\ncube {}written by {}, of {}", detector_json,
                        files_identity({cube}), h.software_version, h.config_json),
            pulses};
}

Model make_model(const DetectorConfig& cfg, const sim::CubeHeader& h) {
    struct Make {
        const sim::CubeHeader& h;
        Model operator()(const GeigerConfig& g) const {
            return Model(std::in_place_type<GeigerApd>, g, h.rows, h.cols);
        }
        Model operator()(const LinearConfig& l) const {
            return Model(std::in_place_type<LinearApd>, l);
        }
    };
    return std::visit(Make{h}, cfg);
}

// One pulse through each mode's model (every pixel at once for Geiger mode, whose crosstalk
// couples them; pixel by pixel for linear mode).
void detect_with(const GeigerApd& m, PulseDetector::Pulse& s) {
    GeigerStats gs;
    m.detect_pulse(s.pixels, s.detections, gs, s.geiger_scratch);
}

void detect_with(const LinearApd& m, PulseDetector::Pulse& s) {
    LinearStats ls;
    const bool wf = m.config().waveform_output;
    s.waveforms.resize(wf ? s.pixels.size() : 0);
    for (size_t p = 0; p < s.pixels.size(); ++p)
        m.detect(s.pixels[p], s.detections, ls, wf ? &s.waveforms[p] : nullptr, s.scratch);
}

}  // namespace

PulseDetector::PulseDetector(const DetectorConfig& cfg, const sim::CubeHeader& h)
    : cfg_(cfg), header_(h), calibration_(calibrate(cfg, h)), model_(make_model(cfg, h)) {}

PulseDetector::~PulseDetector() = default;

void PulseDetector::build_inputs(Pulse& s) const {
    const sim::CubeHeader& h = header_;
    const uint32_t n = h.rows * h.cols;
    s.pixels.assign(n, PixelInput{});
    for (uint32_t p = 0; p < n; ++p) {
        PixelInput& in = s.pixels[p];
        in.pulse = uint32_t(s.record.index);
        in.row = p / h.cols, in.col = p % h.cols;
        in.gate_start_s = s.record.gate_start_s;
        in.bin_s = h.gate_delta_s;
        in.n_bins = h.n_bins;
        in.background_hz = s.background[p];
    }
    s.with_signal = 0;
    for (size_t i = 0; i < s.spans.row.size(); ++i) {
        PixelInput& in = s.pixels[s.spans.row[i] * h.cols + s.spans.col[i]];
        in.first_bin = s.spans.first_bin[i];
        in.signal_photons =
            std::span<const float>(s.spans.values.data() + s.spans.offset[i], s.spans.length[i]);
        double sum = 0;
        for (float v : in.signal_photons) sum += v;
        s.with_signal += sum > 0;
    }
}

void PulseDetector::detect(Pulse& s) const {
    build_inputs(s);
    s.detections.clear();
    std::visit([&](const auto& m) { detect_with(m, s); }, model_);
    // Pixels with signal that got a signal detection.
    s.detected = 0;
    std::vector<uint8_t>& hit = s.hit;
    hit.assign(s.pixels.size(), 0);
    for (const Detection& d : s.detections)
        if (d.label == Label::kSignal) hit[d.row * header_.cols + d.col] = 1;
    for (size_t p = 0; p < s.pixels.size(); ++p)
        if (hit[p]) {
            double sum = 0;
            for (float v : s.pixels[p].signal_photons) sum += v;
            s.detected += sum > 0;
        }
}

DetectStats run_detect(const DetectorConfig& cfg, const std::string& detector_json,
                       const DetectOptions& opt, Progress& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    const int threads = opt.threads > 0 ? opt.threads : int(tbb::info::default_concurrency());
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    // Streamed: memory that does not grow with the number of pulses (one block of records).
    sim::CubeReader cube(opt.cube, sim::PulseTable::kStreamed);
    const sim::CubeHeader& h = cube.header();
    const uint64_t seed = std::visit([](const auto& c) { return c.seed; }, cfg);
    DetectionsWriter writer(opt.output, h, cube.los_rx(), mode_name(cfg), detector_json, seed);
    const PulseDetector detector(cfg, h);
    writer.write_calibration(detector.calibration());

    const GeigerConfig* geiger = std::get_if<GeigerConfig>(&cfg);
    const LinearConfig* linear = std::get_if<LinearConfig>(&cfg);
    const uint32_t accumulate = geiger ? geiger->accumulate_pulses : 0;
    std::vector<uint32_t> histogram(accumulate ? size_t(h.rows) * h.cols * h.n_bins : 0, 0);
    uint64_t hist_first = 0, hist_pulses = 0;

    DetectStats st;
    st.gate_s = h.n_bins * h.gate_delta_s;
    // Pulses in flight. The two serial filters stop the line now and then for a long while: the
    // reader inflating its next block of 4096 pulses, the writer deflating its buffered pulse
    // table. With only threads + 1 tokens the parallel filter then starves (the peer survey ran at
    // 1.2-1.3 cores of 2); kSlotsPerThread per thread let it run on through those pauses.
    const size_t tokens = size_t(threads) * kSlotsPerThread + 1;
    std::vector<Slot> slots(tokens);
    SlotPool<Slot> pool(slots);
    uint64_t next = 0;
    const uint64_t total = cube.pulse_count();

    // The in-order writer's step, for a pulse just detected or one replayed from the journal.
    auto take = [&](Slot& s) {
        writer.write_pulse(s.record, s.detections, s.background);
        writer.add_signal_counts(s.with_signal, s.detected);
        for (size_t p = 0; p < s.waveforms.size(); ++p)
            writer.write_waveform(uint32_t(s.record.index), uint32_t(p / h.cols),
                                  uint32_t(p % h.cols), s.record.gate_start_s,
                                  linear->sample_period_s, s.waveforms[p]);
        st.waveforms += s.waveforms.size();
        if (accumulate) {
            for (const Detection& d : s.detections) {
                const double k = std::floor((d.time_s - s.record.gate_start_s) / h.gate_delta_s);
                if (k >= 0 && k < h.n_bins)
                    ++histogram[(size_t(d.row) * h.cols + d.col) * h.n_bins + size_t(k)];
            }
            if (++hist_pulses == accumulate || s.record.index + 1 == total) {
                writer.write_histogram(hist_first, hist_pulses, histogram);
                std::fill(histogram.begin(), histogram.end(), 0u);
                hist_first = s.record.index + 1, hist_pulses = 0;
                ++st.histograms;
            }
        }
        for (const Detection& d : s.detections) ++st.by_label[int(d.label)];
        st.detections += s.detections.size();
        st.pixel_pulses_with_signal += s.with_signal;
        st.pixel_pulses_with_signal_detected += s.detected;
        st.pixels += s.pixels.size();
        ++st.pulses;
        progress.advance();
    };

    const uint64_t pixels = uint64_t(h.rows) * h.cols;
    std::optional<ResumeJournal> journal;
    // A pulse's journal frame, made on the worker that detected it (the serial step only writes).
    std::vector<std::vector<char>> frames(opt.journal ? tokens : 0);
    if (opt.journal) {
        journal.emplace(opt.output, journal_key(opt.cube, h, detector_json, total), opt.resume,
                        kDetectedFrame, "detect --resume, or photongate run again,");
        if (!journal->opened_note().empty()) log::info("detect", "{}", journal->opened_note());
        journal->replay([&](const std::vector<char>& payload, uint64_t index) {
            if (!decode_detected(payload, pixels, slots[0]) || slots[0].record.index != index)
                throw InputError(journal->path().string(),
                                 fmt::format("the resume journal changed while it was read "
                                             "(pulse {})",
                                             index));
            take(slots[0]);
        });
        next = journal->resumed();
        st.resumed = next;
    }

    tbb::parallel_pipeline(
        tokens, tbb::make_filter<void, Slot*>(tbb::filter_mode::serial_in_order,
                                              [&](tbb::flow_control& fc) -> Slot* {
                                                  if (next >= total) {
                                                      fc.stop();
                                                      return nullptr;
                                                  }
                                                  Slot* s = pool.take();
                                                  s->record = cube.record(next);
                                                  cube.read_pulse(next, s->spans);
                                                  s->background = cube.background_rate_hz(next);
                                                  ++next;
                                                  return s;
                                              }) &
                    tbb::make_filter<Slot*, Slot*>(tbb::filter_mode::parallel,
                                                   [&](Slot* s) {
                                                       detector.detect(*s);
                                                       if (journal) {
                                                           std::vector<char>& f =
                                                               frames[s - slots.data()];
                                                           f.clear();
                                                           append_detected_frame(*s, f);
                                                       }
                                                       return s;
                                                   }) &
                    tbb::make_filter<Slot*, void>(tbb::filter_mode::serial_in_order, [&](Slot* s) {
                        take(*s);
                        if (journal) journal->append(frames[s - slots.data()]);
                        pool.give(s);
                    }));
    writer.finish();
    if (journal) journal->complete();
    st.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return st;
}

}  // namespace photongate::detect
