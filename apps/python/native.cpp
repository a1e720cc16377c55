// photongate._native: the CLI's command runner and the cube and detections readers for Python
// (the package around it is apps/python/photongate/__init__.py; docs/python.md).
//
// Commands run through app::run_command_line, the code the photongate binary runs, so the
// validation and the messages are the CLI's; its errors become Python exceptions of the same
// kind (UsageError, ConfigError, InputError, ExternalError, all PhotongateError). The readers are
// the C++ readers (the same checks of a damaged file) and hand back numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "detect/detect_records.h"
#include "sim/core/error.h"
#include "sim/core/version.h"
#include "sim/sim_records.h"

namespace py = pybind11;

namespace photongate::python {
namespace {

template <class T>
py::array_t<T> array_of(const std::vector<T>& v) {
    return py::array_t<T>(py::ssize_t(v.size()), v.data());
}

// An n × k array from n records, k values each, taken by `get(record, j)`.
template <class R, class F>
py::array_t<double> table(const std::vector<R>& records, py::ssize_t k, F get) {
    py::array_t<double> a({py::ssize_t(records.size()), k});
    auto m = a.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < py::ssize_t(records.size()); ++i)
        for (py::ssize_t j = 0; j < k; ++j) m(i, j) = get(records[size_t(i)], j);
    return a;
}

// The per-pulse table, as the file's /pulses columns (quaternions as w, x, y, z).
py::dict pulse_table(const std::vector<sim::PulseRecord>& p) {
    py::dict d;
    auto column = [&](auto get) {
        py::array_t<double> a(py::ssize_t(p.size()));
        auto m = a.mutable_unchecked<1>();
        for (size_t i = 0; i < p.size(); ++i) m(py::ssize_t(i)) = double(get(p[i]));
        return a;
    };
    auto vec3 = [&](auto member) {
        return table(p, 3, [member](const sim::PulseRecord& r, py::ssize_t j) {
            return (r.*member)[int(j)];
        });
    };
    auto quat = [&](auto member) {
        return table(p, 4, [member](const sim::PulseRecord& r, py::ssize_t j) {
            const glm::dquat& q = r.*member;
            return j == 0 ? q.w : j == 1 ? q.x : j == 2 ? q.y : q.z;
        });
    };
    d["emission_time_s"] = column([](const sim::PulseRecord& r) { return r.emission_time_s; });
    d["gate_start_s"] = column([](const sim::PulseRecord& r) { return r.gate_start_s; });
    d["task"] = column([](const sim::PulseRecord& r) { return r.task; });
    d["flight_line"] = column([](const sim::PulseRecord& r) { return r.flight_line; });
    d["total_counts"] = column([](const sim::PulseRecord& r) { return r.total_counts; });
    d["span_start"] = column([](const sim::PulseRecord& r) { return double(r.span_start); });
    d["span_count"] = column([](const sim::PulseRecord& r) { return double(r.span_count); });
    d["platform_position_enu_m"] = vec3(&sim::PulseRecord::platform_position_enu);
    d["reported_platform_position_enu_m"] = vec3(&sim::PulseRecord::reported_position_enu);
    d["platform_q_enu_from_body"] = quat(&sim::PulseRecord::q_enu_from_body);
    d["reported_platform_q_enu_from_body"] = quat(&sim::PulseRecord::reported_q_enu_from_body);
    d["mount_angles_rad"] = vec3(&sim::PulseRecord::mount_angles_rad);
    d["source_position_enu_m"] = vec3(&sim::PulseRecord::source_position_enu);
    d["receiver_position_enu_m"] = vec3(&sim::PulseRecord::receiver_position_enu);
    return d;
}

py::dict header_dict(const sim::CubeHeader& h) {
    py::dict d;
    d["rows"] = h.rows, d["cols"] = h.cols, d["n_bins"] = h.n_bins, d["n_pulses"] = h.n_pulses;
    d["gate_start_s"] = h.gate_start_s, d["gate_stop_s"] = h.gate_stop_s,
    d["gate_delta_s"] = h.gate_delta_s;
    d["gate_mode"] = h.gate_mode;
    d["wavelength_m"] = h.wavelength_m, d["pulse_shape"] = h.pulse_shape,
    d["pulse_fwhm_s"] = h.pulse_fwhm_s;
    d["pulse_energy_j"] = h.pulse_energy_j, d["divergence_rad"] = h.divergence_rad,
    d["beam_profile"] = h.beam_profile;
    d["ifov_x_rad"] = h.ifov_x_rad, d["ifov_y_rad"] = h.ifov_y_rad;
    d["aperture_diameter_m"] = h.aperture_diameter_m,
    d["optics_transmission"] = h.optics_transmission;
    d["origin_lat_deg"] = h.origin_lat_deg, d["origin_lon_deg"] = h.origin_lon_deg,
    d["origin_h_m"] = h.origin_h_m;
    d["crs_wkt"] = h.crs_wkt, d["motion"] = h.motion, d["mount"] = h.mount;
    d["seed"] = h.seed, d["photons_per_pulse_modeled"] = h.photons_per_pulse_modeled;
    d["software_version"] = h.software_version;
    d["config"] = py::module_::import("json").attr("loads")(
        h.config_json.empty() ? std::string("null") : h.config_json);
    return d;
}

py::array_t<double> los_array(const std::vector<glm::dvec3>& los) {
    return table(los, 3, [](const glm::dvec3& v, py::ssize_t j) { return v[int(j)]; });
}

// The whole cube: header, pulse table, lines of sight and every span (pulse, row, col,
// first_bin, length, offset into values) with the values.
py::dict read_cube(const std::string& path) {
    const sim::CubeReader cube(path);
    const sim::CubeHeader& h = cube.header();
    std::vector<uint32_t> pulse, row, col, first_bin, length;
    std::vector<uint64_t> offset;
    std::vector<float> values;
    sim::PulseSpans s;
    for (uint64_t p = 0; p < h.n_pulses; ++p) {
        cube.read_pulse(p, s);
        for (size_t i = 0; i < s.row.size(); ++i) {
            pulse.push_back(uint32_t(p)), row.push_back(s.row[i]), col.push_back(s.col[i]);
            first_bin.push_back(s.first_bin[i]), length.push_back(s.length[i]);
            offset.push_back(values.size() + s.offset[i]);
        }
        values.insert(values.end(), s.values.begin(), s.values.end());
    }
    py::dict spans;
    spans["pulse"] = array_of(pulse), spans["row"] = array_of(row), spans["col"] = array_of(col);
    spans["first_bin"] = array_of(first_bin), spans["length"] = array_of(length),
    spans["offset"] = array_of(offset);
    py::dict d;
    d["header"] = header_dict(h);
    d["pulses"] = pulse_table(cube.pulses());
    d["los_rx"] = los_array(cube.los_rx());
    d["spans"] = spans;
    d["values"] = array_of(values);
    return d;
}

py::dict read_detections(const std::string& path) {
    const detect::DetectionsReader det(path, detect::PulseColumns::kAll);
    const auto& v = det.detections();
    std::vector<uint32_t> pulse(v.size()), row(v.size()), col(v.size());
    std::vector<double> time_s(v.size());
    std::vector<float> amplitude(v.size()), width_s(v.size());
    std::vector<uint8_t> return_number(v.size()), return_count(v.size()), label(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
        pulse[i] = v[i].pulse, row[i] = v[i].row, col[i] = v[i].col, time_s[i] = v[i].time_s,
        amplitude[i] = v[i].amplitude, width_s[i] = v[i].width_s;
        return_number[i] = v[i].return_number, return_count[i] = v[i].return_count,
        label[i] = uint8_t(v[i].label);
    }
    py::dict d;
    d["header"] = header_dict(det.cube_header());
    d["mode"] = det.mode();
    d["detector"] = py::module_::import("json").attr("loads")(det.detector_json());
    d["calibration"] = py::module_::import("json").attr("loads")(det.calibration().to_json());
    d["pulses"] = pulse_table(det.pulses());
    d["los_rx"] = los_array(det.los_rx());
    py::dict t;
    t["pulse"] = array_of(pulse), t["row"] = array_of(row), t["col"] = array_of(col),
    t["time_s"] = array_of(time_s);
    t["amplitude"] = array_of(amplitude), t["return_number"] = array_of(return_number);
    t["width_s"] = array_of(width_s);  // NaN where the file has none (Geiger mode)
    t["return_count"] = array_of(return_count), t["label"] = array_of(label);
    d["detections"] = t;
    d["labels"] =
        py::make_tuple("signal", "background", "dark", "crosstalk", "afterpulse", "thermal");
    return d;
}

}  // namespace
}  // namespace photongate::python

PYBIND11_MODULE(_native, m) {
    using namespace photongate;
    m.doc() = "photongate's command runner and file readers (use the photongate package)";
    m.attr("__version__") = software_version();
    m.attr("binary_path") = PHOTONGATE_BINARY_PATH;  // the photongate binary built with the module
    static py::exception<Error> base(m, "PhotongateError", PyExc_RuntimeError);
    static py::exception<UsageError> usage(m, "UsageError", base.ptr());
    static py::exception<ConfigError> config(m, "ConfigError", base.ptr());
    static py::exception<InputError> input(m, "InputError", base.ptr());
    static py::exception<ExternalError> external(m, "ExternalError", base.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const UsageError& e) {
            usage(e.what());
        } catch (const ConfigError& e) {
            config(e.what());
        } catch (const InputError& e) {
            input(e.what());
        } catch (const ExternalError& e) {
            external(e.what());
        } catch (const Error& e) {
            base(e.what());
        }
    });
    m.def(
        "run_command_line",
        [](const std::vector<std::string>& args) {
            py::gil_scoped_release release;  // the command runs on its own threads
            // One command at a time: commands configure the process (the log, the LAZ
            // converter) as the CLI does once per process.
            static std::mutex one_at_a_time;
            const std::lock_guard lock(one_at_a_time);
            return app::run_command_line(args);
        },
        py::arg("args"),
        "Runs `photongate ARGS...` in this process; returns its exit status, raises its errors.");
    m.def("read_cube", &python::read_cube, py::arg("path"),
          "A cube file as a dict of numpy arrays.");
    m.def("read_detections", &python::read_detections, py::arg("path"),
          "A detections file as a dict of numpy arrays.");
}
