// What both halves of the bad-input catalogue use (bad_inputs_test.cpp, catalogue_test.cpp; one
// test binary): a scratch directory, the CLI runner, file writing, and one small good cube and
// detections file, made once for the whole binary, to damage.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

#include "tests/support/cli_support.h"

namespace photongate::test::bad {

namespace fs = std::filesystem;

inline const std::string kSource = PHOTONGATE_SOURCE_DIR;
inline const std::string kExample = kSource + "/examples/flat_plane/scene.json";
inline const std::string kGeiger = kSource + "/examples/detectors/gmapd_32x32.json";
inline const std::string kLinear = kSource + "/examples/detectors/linear_waveform.json";

inline fs::path temp_dir() {
    return cli_scratch_dir("bad_inputs");
}
inline CliResult run(const std::string& args) {
    return run_cli(args, temp_dir());
}

inline fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
}

// Runs a /usr/bin/python3 script (h5py, GDAL) that damages a file.
inline void python(const std::string& code) {
    const fs::path script = write("script.py", code);
    ASSERT_EQ(std::system(("/usr/bin/python3 " + script.string()).c_str()), 0) << code;
}

// A copy of the HDF5 file `good` named `name` in the scratch directory, damaged by `edit`, Python
// run with `f` the file opened by h5py for writing (and numpy as np).
inline fs::path damaged_h5(const fs::path& good, const std::string& name, const std::string& edit) {
    const fs::path out = temp_dir() / name;
    fs::copy_file(good, out, fs::copy_options::overwrite_existing);
    python("import h5py, numpy as np\nf = h5py.File('" + out.string() + "', 'r+')\n" + edit + "\n");
    return out;
}

// A damaged file's case: its name, the edit (damaged_h5) and what the message must name.
struct EditCase {
    const char* name;
    std::string edit;
    std::initializer_list<std::string> names;
};

inline const fs::path& good_cube() {
    static const fs::path p = [] {
        const fs::path c = temp_dir() / "good_cube.h5";
        const CliResult r =
            run("simulate " + kExample +
                " --photons 5000 --set tasks[0].pulses=2 -q --overwrite -o " + c.string());
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return c;
    }();
    return p;
}

inline const fs::path& good_detections() {
    static const fs::path p = [] {
        const fs::path d = temp_dir() / "good_linear_det.h5";
        const CliResult r = run("detect " + good_cube().string() + " --detector " + kLinear +
                                " -q --overwrite -o " + d.string());
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return d;
    }();
    return p;
}

// A non-zero exit `code` with every one of `names` in the message, and no "internal error".
inline void expect_error(const CliResult& r, int code, std::initializer_list<std::string> names) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    for (const auto& n : names)
        EXPECT_NE(r.err.find(n), std::string::npos) << "missing '" << n << "' in: " << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}

}  // namespace photongate::test::bad
