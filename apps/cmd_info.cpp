#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "apps/command.h"
#include "apps/pipeline/file_summary.h"
#include "detect/detect_records.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/sim_records.h"

// `photongate info`: picks the file's summary (apps/pipeline/file_summary.h) and prints it.
namespace photongate::app {
namespace {

struct InfoArgs {
    std::string file;
    bool json = false;
    bool schema = false;
    int64_t max_pulses = 20;
    std::vector<OptionSpec> options() {
        return {
            {"file", "file to describe", &file, false},
            {"--schema", "print the cube file schema as a Markdown table", &schema, false},
            {"--json", "machine-readable output", &json, false},
            {"--max-pulses", "pulses listed in the human-readable table", &max_pulses, false},
        };
    }
};

int info_cube(const InfoArgs& a) {
    // With --json each pulse's line goes to a scratch file as it is read; stdout gets the whole
    // object only once every pulse is read, so a cube that fails half-way prints no JSON at all,
    // and memory does not grow with the pulses (a million-pulse cube's JSON is 2 GB).
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> pulse_lines(
        a.json ? std::tmpfile() : nullptr, [](std::FILE* f) { return f ? std::fclose(f) : 0; });
    if (a.json && !pulse_lines)
        throw InputError(a.file,
                         std::string("cannot make a scratch file: ") + std::strerror(errno));
    std::vector<CubePulse> listed;  // the text listing's first --max-pulses pulses
    uint64_t seen = 0;
    const CubeSummary s = summarize_cube(a.file, [&](const CubePulse& p) {
        if (a.json) {
            const std::string line = (seen ? ",\n    " : "\n    ") + to_json(p).dump();
            if (std::fwrite(line.data(), 1, line.size(), pulse_lines.get()) != line.size())
                throw InputError(
                    a.file, std::string("cannot write the scratch file: ") + std::strerror(errno));
        } else if (int64_t(seen) < a.max_pulses) {
            listed.push_back(p);
        }
        ++seen;
    });
    if (a.json) {
        // The pulses first, then the rest of the object (dump(2) less its opening brace).
        const std::string rest =
            to_json(s).dump(2, ' ', false, nlohmann::json::error_handler_t::replace).substr(2);
        std::cout << "{\n  \"pulses\": [";
        std::rewind(pulse_lines.get());
        char buf[1 << 16];
        for (size_t n; (n = std::fread(buf, 1, sizeof buf, pulse_lines.get())) > 0;)
            std::cout.write(buf, std::streamsize(n));
        std::cout << "\n  ],\n" << rest << "\n";
        return 0;
    }
    std::cout << to_text(s, listed);
    return 0;
}

// A detections file's or a LAS file's summary, as JSON or text.
template <class Summary>
int print(const Summary& s, bool json) {
    if (json)
        std::cout << to_json(s).dump(2) << "\n";
    else
        std::cout << to_text(s);
    return 0;
}

int run_info(const InfoArgs& a, const GlobalOptions&) {
    if (a.schema) {
        std::cout << "| path (@ = root attribute) | type | unit | meaning |\n|---|---|---|---|\n";
        for (const auto& f : sim::cube_schema())
            std::cout << fmt::format("| `{}` | {} | {} | {} |\n", f.path, f.type, f.unit,
                                     f.meaning);
        return 0;
    }
    if (a.file.empty()) throw UsageError("info: a FILE is required (or --schema)");
    const std::string ext = std::filesystem::path(a.file).extension().string();
    if (ext == ".las" || ext == ".laz" || ext == ".LAS" || ext == ".LAZ")
        return print(summarize_las(a.file), a.json);
    std::string format;
    {
        const h5::File f = h5::File::open(a.file);
        if (!f.has_attr("format"))
            throw InputError(a.file, "HDF5 file without a photongate 'format' attribute");
        format = f.attr_string("format");
    }
    if (format == detect::kDetectionsFormat) return print(summarize_detections(a.file), a.json);
    return info_cube(a);
}

}  // namespace

CommandSpec info_command(GlobalOptions& g) {
    return command_spec<InfoArgs>(
        "info",
        "describe a file: a cube (shape, gate, counts, arrival times), detections (labels, Pd, "
        "false alarms) or LAS (header, CRS, units, classes)",
        g, run_info);
}

}  // namespace photongate::app
