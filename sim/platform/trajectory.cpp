#include "sim/platform/trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "sim/core/error.h"
#include "sim/core/frames.h"
#include "sim/core/units.h"

namespace photongate::sim {

SampledTrajectory::SampledTrajectory(std::vector<PoseSample> samples, bool cubic,
                                     std::string source)
    : samples_(std::move(samples)), cubic_(cubic), source_(std::move(source)) {
    if (samples_.size() < 2) throw InputError(source_, "a trajectory needs at least 2 samples");
    // Keep neighbouring quaternions in one hemisphere so slerp takes the short way.
    for (size_t i = 1; i < samples_.size(); ++i)
        if (glm::dot(samples_[i - 1].pose.q_enu_from_body, samples_[i].pose.q_enu_from_body) < 0)
            samples_[i].pose.q_enu_from_body = -samples_[i].pose.q_enu_from_body;
}

Pose SampledTrajectory::at(double t) const {
    if (!(t >= t_begin() && t <= t_end()))
        throw InputError(
            source_, fmt::format("time {:.6f} s is outside the trajectory [{:.6f}, {:.6f}] s", t,
                                 t_begin(), t_end()));
    size_t i = size_t(std::upper_bound(samples_.begin(), samples_.end(), t,
                                       [](double x, const PoseSample& s) { return x < s.t_s; }) -
                      samples_.begin());
    if (i == 0) i = 1;
    if (i >= samples_.size()) i = samples_.size() - 1;
    const PoseSample& a = samples_[i - 1];
    const PoseSample& b = samples_[i];
    const double h = b.t_s - a.t_s, u = (t - a.t_s) / h;
    Pose p;
    p.q_enu_from_body =
        glm::normalize(glm::slerp(a.pose.q_enu_from_body, b.pose.q_enu_from_body, u));
    if (!cubic_ || samples_.size() < 3) {
        p.position_enu = a.pose.position_enu + u * (b.pose.position_enu - a.pose.position_enu);
        return p;
    }
    // Cubic Hermite with Catmull–Rom tangents (one-sided at the ends), exact at the samples.
    auto tangent = [&](size_t k) {
        const size_t lo = k == 0 ? 0 : k - 1, hi = std::min(k + 1, samples_.size() - 1);
        return (samples_[hi].pose.position_enu - samples_[lo].pose.position_enu) /
               (samples_[hi].t_s - samples_[lo].t_s);
    };
    const glm::dvec3 m0 = tangent(i - 1) * h, m1 = tangent(i) * h;
    const double u2 = u * u, u3 = u2 * u;
    p.position_enu = (2 * u3 - 3 * u2 + 1) * a.pose.position_enu + (u3 - 2 * u2 + u) * m0 +
                     (-2 * u3 + 3 * u2) * b.pose.position_enu + (u3 - u2) * m1;
    return p;
}

SampledTrajectory load_trajectory_csv(const std::filesystem::path& path, const LocalFrame& frame,
                                      bool cubic) {
    const std::string name = path.string();
    std::ifstream in(path);
    if (!in) throw InputError(name, "cannot open trajectory file");
    static const std::vector<std::string> kColumns = {"time_s",   "lat_deg",   "lon_deg",    "h_m",
                                                      "roll_deg", "pitch_deg", "heading_deg"};
    std::vector<int> col(kColumns.size(), -1);
    std::vector<PoseSample> samples;
    std::string line;
    size_t line_no = 0;
    bool header = false;
    size_t n_fields = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.find_first_not_of(" \t") == std::string::npos) continue;
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string cell; std::getline(ss, cell, ',');) {
            const auto a = cell.find_first_not_of(" \t"), b = cell.find_last_not_of(" \t");
            f.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
        }
        if (!header) {
            for (size_t k = 0; k < kColumns.size(); ++k)
                for (size_t j = 0; j < f.size(); ++j)
                    if (f[j] == kColumns[k]) col[k] = int(j);
            for (size_t k = 0; k < kColumns.size(); ++k)
                if (col[k] < 0)
                    throw InputError(fmt::format("{}:{}", name, line_no),
                                     "header has no column '" + kColumns[k] +
                                         "' (needs time_s, lat_deg, lon_deg, h_m, roll_deg, "
                                         "pitch_deg, heading_deg)");
            header = true;
            n_fields = f.size();
            continue;
        }
        if (f.size() != n_fields)
            throw InputError(fmt::format("{}:{}", name, line_no),
                             fmt::format("{} fields, the header has {}", f.size(), n_fields));
        double v[7];
        for (size_t k = 0; k < 7; ++k) {
            const std::string& s = f[size_t(col[k])];
            char* end = nullptr;
            v[k] = std::strtod(s.c_str(), &end);
            if (s.empty() || *end != '\0' || !std::isfinite(v[k]))
                throw InputError(fmt::format("{}:{}", name, line_no),
                                 fmt::format("{} = '{}' is not a number", kColumns[k], s));
        }
        if (std::abs(v[1]) > 90 || std::abs(v[2]) > 360)
            throw InputError(fmt::format("{}:{}", name, line_no),
                             fmt::format("lat_deg = {} / lon_deg = {} out of range", v[1], v[2]));
        if (!samples.empty() && !(v[0] > samples.back().t_s))
            throw InputError(
                fmt::format("{}:{}", name, line_no),
                fmt::format("time_s goes backwards ({} s after {} s)", v[0], samples.back().t_s));
        PoseSample s;
        s.t_s = v[0];
        s.pose.position_enu = frame.enu_from_geodetic({v[1] * kDegToRad, v[2] * kDegToRad, v[3]});
        s.pose.q_enu_from_body =
            quat_enu_from_body_rph(v[4] * kDegToRad, v[5] * kDegToRad, v[6] * kDegToRad);
        samples.push_back(s);
    }
    if (!header) throw InputError(name, "empty trajectory file (no header row)");
    if (samples.size() < 2) throw InputError(name, "a trajectory needs at least 2 samples");
    return SampledTrajectory(std::move(samples), cubic, name);
}

glm::dvec3 FlightLine::direction_enu() const {
    return {std::sin(heading_rad), std::cos(heading_rad), 0.0};
}

int FlightPlan::line_at(double t) const {
    for (size_t i = 0; i < lines_.size(); ++i)
        if (t >= lines_[i].start_s && t <= lines_[i].end_s()) return int(i);
    return -1;
}

Pose FlightPlan::at(double t) const {
    const int i = line_at(t);
    if (i < 0)
        throw InputError("platform.flight_lines",
                         fmt::format("no flight line is flown at t = {:.6f} s", t));
    const FlightLine& l = lines_[size_t(i)];
    Pose p;
    p.position_enu = l.start_enu + l.speed_mps * (t - l.start_s) * l.direction_enu();
    p.q_enu_from_body = quat_enu_from_body_rph(0.0, 0.0, l.heading_rad);
    return p;
}

}  // namespace photongate::sim
