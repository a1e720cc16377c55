#include "detect/detect_records.h"

#include <fmt/format.h>

#include <cmath>
#include <optional>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"

namespace photongate::detect {

struct DetectionsWriter::Impl {
    h5::File file;
    h5::AppendableDataset pulse, row, col, time, amplitude, ret_num, ret_count, label;
    std::optional<h5::AppendableDataset> width;  // linear mode only
    sim::PulseTableWriter pulses;
    h5::AppendableDataset hist, hist_first, hist_count;
    bool hist_ready = false;
    h5::AppendableDataset wf_samples, wf_pulse, wf_row, wf_col, wf_start;
    uint64_t wf_len = 0;
    double wf_period = 0;
    std::vector<uint32_t> b_pulse, b_row, b_col;
    std::vector<double> b_time;
    std::vector<float> b_amp, b_width;
    std::vector<uint8_t> b_num, b_count, b_label;
    size_t buffered_pulses = 0;
};

DetectionsWriter::DetectionsWriter(const std::filesystem::path& path, const sim::CubeHeader& cube,
                                   const std::vector<glm::dvec3>& los_rx, const std::string& mode,
                                   const std::string& detector_json, uint64_t seed)
    : final_path_(path), partial_path_(path.string() + ".partial"), cube_(cube) {
    std::error_code ec;
    if (path.has_parent_path() && !std::filesystem::is_directory(path.parent_path(), ec))
        throw InputError(path.string(), "output directory does not exist");
    impl_ = std::make_unique<Impl>();
    auto& f = impl_->file = h5::File::create(partial_path_);
    f.write_attr("format", std::string(kDetectionsFormat));
    f.write_attr("format_version", kDetectionsFormatVersion);
    f.write_attr("complete", int64_t(0));
    sim::write_common_attributes(f, cube);
    f.write_attr("detector_mode", mode);
    f.write_attr("detector_json", detector_json);
    f.write_attr("detector_seed", int64_t(seed));
    std::vector<double> los;
    for (const auto& d : los_rx) los.insert(los.end(), {d.x, d.y, d.z});
    f.create_group("focal_plane").write<double>("los_rx", los, {cube.rows, cube.cols, 3});
    h5::Location d = f.create_group("detections");
    impl_->pulse = d.create_appendable<uint32_t>("pulse", {}, 16384);
    impl_->row = d.create_appendable<uint32_t>("row", {}, 16384);
    impl_->col = d.create_appendable<uint32_t>("col", {}, 16384);
    impl_->time = d.create_appendable<double>("time_s", {}, 16384);
    impl_->amplitude = d.create_appendable<float>("amplitude", {}, 16384);
    impl_->ret_num = d.create_appendable<uint8_t>("return_number", {}, 16384);
    impl_->ret_count = d.create_appendable<uint8_t>("return_count", {}, 16384);
    impl_->label = d.create_appendable<uint8_t>("label", {}, 16384);
    if (mode == "linear") impl_->width = d.create_appendable<float>("width_s", {}, 16384);
    impl_->pulses = sim::PulseTableWriter(f.create_group("pulses"), cube.rows, cube.cols);
}

DetectionsWriter::~DetectionsWriter() {
    if (finished_) return;
    impl_.reset();
    std::error_code ec;
    std::filesystem::remove(partial_path_, ec);
}

void DetectionsWriter::write_pulse(sim::PulseRecord r, std::span<const Detection> det,
                                   std::span<const float> background) {
    if (r.index != pulses_)
        throw Error(
            fmt::format("internal error: detections pulse {} written as {}", r.index, pulses_));
    Impl& m = *impl_;
    r.span_start = detections_;
    r.span_count = det.size();
    for (const Detection& d : det) {
        m.b_pulse.push_back(d.pulse), m.b_row.push_back(d.row), m.b_col.push_back(d.col);
        m.b_time.push_back(d.time_s), m.b_amp.push_back(d.amplitude);
        if (m.width) m.b_width.push_back(d.width_s);
        m.b_num.push_back(d.return_number), m.b_count.push_back(d.return_count),
            m.b_label.push_back(uint8_t(d.label));
    }
    m.pulses.append(r, background);
    detections_ += det.size();
    ++pulses_;
    if (++m.buffered_pulses >= 4096 || m.b_time.size() > (1u << 20)) flush();
}

void DetectionsWriter::flush() {
    Impl& m = *impl_;
    auto put = [](h5::AppendableDataset& d, auto& v) {
        d.append(std::span<const typename std::decay_t<decltype(v)>::value_type>(v));
        v.clear();
    };
    put(m.pulse, m.b_pulse), put(m.row, m.b_row), put(m.col, m.b_col), put(m.time, m.b_time);
    put(m.amplitude, m.b_amp), put(m.ret_num, m.b_num), put(m.ret_count, m.b_count),
        put(m.label, m.b_label);
    if (m.width) put(*m.width, m.b_width);
    m.buffered_pulses = 0;
}

void DetectionsWriter::write_histogram(uint64_t first_pulse, uint64_t pulses,
                                       std::span<const uint32_t> h) {
    Impl& m = *impl_;
    if (!m.hist_ready) {
        h5::Location a = m.file.create_group("accumulation");
        m.hist =
            a.create_appendable<uint32_t>("histogram", {cube_.rows, cube_.cols, cube_.n_bins}, 1);
        m.hist_first = a.create_appendable<uint64_t>("first_pulse", {}, 1024);
        m.hist_count = a.create_appendable<uint64_t>("pulses", {}, 1024);
        m.hist_ready = true;
    }
    m.hist.append(h);
    m.hist_first.append(std::span<const uint64_t>(&first_pulse, 1));
    m.hist_count.append(std::span<const uint64_t>(&pulses, 1));
    ++groups_;
}

void DetectionsWriter::write_waveform(uint32_t pulse, uint32_t row, uint32_t col, double start_s,
                                      double period_s, std::span<const float> samples) {
    Impl& m = *impl_;
    if (m.wf_len == 0) {
        h5::Location w = m.file.create_group("waveforms");
        m.wf_len = samples.size();
        m.wf_period = period_s;
        m.wf_samples = w.create_appendable<float>("samples", {m.wf_len}, 64);
        m.wf_pulse = w.create_appendable<uint32_t>("pulse", {}, 4096);
        m.wf_row = w.create_appendable<uint32_t>("row", {}, 4096);
        m.wf_col = w.create_appendable<uint32_t>("col", {}, 4096);
        m.wf_start = w.create_appendable<double>("start_s", {}, 4096);
        w.write_attr("sample_period_s", period_s);
    }
    if (samples.size() != m.wf_len) throw Error("internal error: waveforms of different lengths");
    m.wf_samples.append(samples);
    m.wf_pulse.append(std::span<const uint32_t>(&pulse, 1));
    m.wf_row.append(std::span<const uint32_t>(&row, 1));
    m.wf_col.append(std::span<const uint32_t>(&col, 1));
    m.wf_start.append(std::span<const double>(&start_s, 1));
}

void DetectionsWriter::write_calibration(const RangeCalibration& c) {
    detect::write_calibration(impl_->file, c);
}

void DetectionsWriter::finish() {
    flush();
    impl_->pulses.finish();
    auto& f = impl_->file;
    f.write_attr("n_pulses", int64_t(pulses_));
    f.write_attr("n_detections", int64_t(detections_));
    f.write_attr("pixel_pulses_with_signal", int64_t(with_signal_));
    f.write_attr("pixel_pulses_with_signal_detected", int64_t(detected_));
    f.write_attr("complete", int64_t(1));
    f.flush();
    impl_.reset();
    std::error_code ec;
    std::filesystem::rename(partial_path_, final_path_, ec);
    if (ec)
        throw InputError(final_path_.string(),
                         "cannot rename the finished file into place: " + ec.message());
    finished_ = true;
}

namespace {

// /pulses/* columns of PulseColumns::kGeoreferencing, with the same length checks as
// sim::read_pulse_table.
std::vector<sim::PulseRecord> read_georeferencing_pulses(const h5::Location& f, uint64_t n) {
    for (const char* name : {"pulses/emission_time_s", "pulses/span_start", "pulses/span_count",
                             "pulses/mount_angles_rad", "pulses/reported_platform_position_enu_m",
                             "pulses/reported_platform_q_enu_from_body", "pulses/flight_line"}) {
        const auto d = f.dims(name);
        if (d.empty() || d[0] != n)
            throw InputError(f.file_name(), fmt::format("{} has {} rows, expected {}", name,
                                                        d.empty() ? 0 : d[0], n));
    }
    const auto t = f.read<double>("pulses/emission_time_s");
    const auto ss = f.read<uint64_t>("pulses/span_start");
    const auto sc = f.read<uint64_t>("pulses/span_count");
    const auto ma = f.read<double>("pulses/mount_angles_rad");
    const auto ep = f.read<double>("pulses/reported_platform_position_enu_m");
    const auto eq = f.read<double>("pulses/reported_platform_q_enu_from_body");
    const auto fl = f.read<int32_t>("pulses/flight_line");
    if (t.size() != n || ss.size() != n || sc.size() != n || ma.size() != 3 * n ||
        ep.size() != 3 * n || eq.size() != 4 * n || fl.size() != n)
        throw InputError(f.file_name(), "/pulses/* columns do not match n_pulses");
    std::vector<sim::PulseRecord> pulses(n);
    for (uint64_t i = 0; i < n; ++i) {
        sim::PulseRecord& r = pulses[i];
        r.index = i;
        r.emission_time_s = t[i];
        r.span_start = ss[i], r.span_count = sc[i];
        r.mount_angles_rad = {ma[3 * i], ma[3 * i + 1], ma[3 * i + 2]};
        r.reported_position_enu = {ep[3 * i], ep[3 * i + 1], ep[3 * i + 2]};
        r.reported_q_enu_from_body =
            glm::dquat(eq[4 * i], eq[4 * i + 1], eq[4 * i + 2], eq[4 * i + 3]);
        r.flight_line = fl[i];
        sim::check_pulse_geometry(f.file_name(),
                                  r);  // the columns not read stay at their valid defaults
    }
    return pulses;
}

}  // namespace

DetectionsReader::DetectionsReader(sim::CubeHeader cube, std::string mode,
                                   std::string detector_json, std::vector<glm::dvec3> los_rx,
                                   RangeCalibration calibration)
    : cube_(std::move(cube)),
      mode_(std::move(mode)),
      detector_json_(std::move(detector_json)),
      los_rx_(std::move(los_rx)),
      calibration_(std::move(calibration)),
      in_memory_(true) {
    cube_.n_pulses = 0;
}

void DetectionsReader::reserve(uint64_t pulses) {
    reserved_pulses_ = pulses;
    pulses_.reserve(pulses);
    detections_.reserve(pulses);
    background_.reserve(pulses * uint64_t(cube_.rows) * cube_.cols);
}

void DetectionsReader::append(sim::PulseRecord r, std::span<const Detection> detections,
                              std::span<const float> background, uint64_t with_signal,
                              uint64_t with_signal_detected) {
    PG_CHECK(in_memory_);
    if (r.index != pulses_.size())
        throw Error(fmt::format("internal error: in-memory detections pulse {} appended as {}",
                                r.index, pulses_.size()));
    r.span_start = detections_.size();
    r.span_count = detections.size();
    pulses_.push_back(r);
    const size_t needed = detections_.size() + detections.size();
    if (needed > detections_.capacity()) {
        // Projected from at least 64 pulses (a bright first pulse alone could ask for gigabytes);
        // before that, doubling.
        size_t room = 2 * std::max<size_t>(detections_.capacity(), detections.size());
        if (reserved_pulses_ > pulses_.size() && pulses_.size() >= 64) {
            const double per_pulse = double(needed) / double(pulses_.size());
            room = std::max(room, size_t(per_pulse * 1.125 * double(reserved_pulses_)) + 1);
        }
        detections_.reserve(std::max(room, needed));
    }
    detections_.insert(detections_.end(), detections.begin(), detections.end());
    background_.insert(background_.end(), background.begin(), background.end());
    with_signal_ += with_signal, with_signal_detected_ += with_signal_detected;
    cube_.n_pulses = pulses_.size();
}

DetectionsReader::DetectionsReader(const std::filesystem::path& path, PulseColumns columns) {
    const std::string name = path.string();
    h5::File f = h5::File::open(path);
    if (!f.has_attr("format") || f.attr_string("format") != kDetectionsFormat)
        throw InputError(
            name,
            "not a photongate detections file (attribute format != \"photongate-detections\")");
    if (f.attr_int("format_version") != kDetectionsFormatVersion)
        throw InputError(name, fmt::format("detections format_version {} is not supported",
                                           f.attr_int("format_version")));
    if (!f.has_attr("complete") || f.attr_int("complete") != 1)
        throw InputError(name, "the detections file is incomplete (its detect run did not finish)");
    cube_ = sim::read_common_attributes(f);
    mode_ = f.attr_string("detector_mode");
    detector_json_ = f.attr_string("detector_json");
    if (f.has_attr("pixel_pulses_with_signal"))
        with_signal_ = uint64_t(f.attr_int("pixel_pulses_with_signal"));
    if (f.has_attr("pixel_pulses_with_signal_detected"))
        with_signal_detected_ = uint64_t(f.attr_int("pixel_pulses_with_signal_detected"));
    pulses_ = columns == PulseColumns::kAll ? sim::read_pulse_table(f, cube_.n_pulses)
                                            : read_georeferencing_pulses(f, cube_.n_pulses);
    calibration_ = read_calibration(f);
    const auto los = f.read<double>("focal_plane/los_rx");
    if (los.size() != size_t(cube_.rows) * cube_.cols * 3)
        throw InputError(name, "focal_plane/los_rx does not match rows × cols");
    for (size_t i = 0; i + 2 < los.size(); i += 3) {
        los_rx_.push_back({los[i], los[i + 1], los[i + 2]});
        sim::check_line_of_sight(name, i / 3, los_rx_.back());
    }
    const auto pulse = f.read<uint32_t>("detections/pulse");
    const auto row = f.read<uint32_t>("detections/row");
    const auto col = f.read<uint32_t>("detections/col");
    const auto time = f.read<double>("detections/time_s");
    const auto amp = f.read<float>("detections/amplitude");
    const auto num = f.read<uint8_t>("detections/return_number");
    const auto cnt = f.read<uint8_t>("detections/return_count");
    const auto lab = f.read<uint8_t>("detections/label");
    // Linear mode's time over threshold; absent (Geiger mode, files written before it) it is
    // unknown, and the walk table's width term is not applied.
    const bool has_width = f.exists("detections/width_s");
    const auto width = has_width ? f.read<float>("detections/width_s") : std::vector<float>{};
    const size_t n = pulse.size();
    for (const auto* v : {&row, &col})
        if (v->size() != n) throw InputError(name, "detection datasets have different lengths");
    if (time.size() != n || amp.size() != n || num.size() != n || cnt.size() != n ||
        lab.size() != n || (has_width && width.size() != n))
        throw InputError(name, "detection datasets have different lengths");
    detections_.resize(n);
    for (size_t i = 0; i < n; ++i) {
        if (lab[i] >= kLabelCount || row[i] >= cube_.rows || col[i] >= cube_.cols ||
            pulse[i] >= cube_.n_pulses)
            throw InputError(
                name, fmt::format("detection {} is out of range (pulse {}, pixel {},{}, label {})",
                                  i, pulse[i], row[i], col[i], int(lab[i])));
        if (!(time[i] >= 0.0) || !std::isfinite(time[i]))
            throw InputError(
                name,
                fmt::format("detection {} (pulse {}): time_s = {} (a time after emission is finite "
                            "and >= 0)",
                            i, pulse[i], time[i]));
        if (has_width && (width[i] < 0.0f || std::isinf(width[i])))
            throw InputError(name, fmt::format("detection {} (pulse {}): width_s = {} (a time "
                                               "over threshold is finite and >= 0, or NaN for "
                                               "unknown)",
                                               i, pulse[i], width[i]));
        detections_[i] = {pulse[i], row[i],        col[i],
                          time[i],  amp[i],        num[i],
                          cnt[i],   Label(lab[i]), has_width ? width[i] : std::nanf("")};
    }
}

DetectionsReader::~DetectionsReader() = default;

}  // namespace photongate::detect
