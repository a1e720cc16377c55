// LAZ (LASzip-compressed LAS) input. LAZ is not decoded here: laz-perf, hobuinc's maintained
// LASzip-compatible codec (npm, WASM), decompresses it into a plain LAS file in a private
// temporary directory, run by Node.js as products/laz/laz_to_las.mjs (no shell; a timeout ends
// a converter that hangs), and LasReader reads that file. Every failure (Node.js or laz-perf
// missing, a truncated or damaged file, a converter that fails or hangs) is an InputError
// naming the LAZ file.
#pragma once

#include <filesystem>

#include "sim/core/units.h"

namespace photongate::products {

// How LAZ is decompressed. Plain data.
struct LazConverter {
    std::filesystem::path node = "node";  // Node.js; a name without '/' is looked up in search_path
    std::string search_path = "/usr/local/bin:/usr/bin:/bin";  // ':'-separated (apps pass $PATH)
    std::filesystem::path script;                              // laz_to_las.mjs
    std::filesystem::path node_modules;  // the node_modules directory holding laz-perf
    // The converter is ended after max(min_timeout, timeout_per_mib · input size in MiB):
    // laz-perf decodes about 1 MiB of LAZ in well under a second.
    Seconds min_timeout{60.0};
    Seconds timeout_per_mib{5.0};
};

// The source tree's converter (products/laz, installed by scripts/install-deps.sh) and "node".
// products/ reads no environment (STYLE §1): the photongate binary overrides these from
// PHOTONGATE_NODE, PHOTONGATE_LAZ_CONVERTER, PHOTONGATE_LAZ_NODE_MODULES and PATH with
// set_laz_converter() before any command runs.
LazConverter default_laz_converter();
// The converter LasReader uses: default_laz_converter() until set_laz_converter() is called.
// Thread-safe.
LazConverter laz_converter();
void set_laz_converter(const LazConverter& converter);

// True if the file holds LASzip-compressed points: bit 7 or 6 of the point format byte, or a
// 'laszip encoded' VLR. False for anything else, including files too short or malformed to
// tell (the LAS reader then reports what is wrong).
bool is_laz_file(const std::filesystem::path& path);

// A plain LAS copy of a LAZ file, in a fresh directory under the system temporary directory;
// the destructor removes both (also when the conversion failed). Not copyable.
class DecompressedLaz {
  public:
    // Runs the converter and waits for it; throws InputError naming `laz` on any failure.
    DecompressedLaz(const std::filesystem::path& laz, const LazConverter& converter);
    ~DecompressedLaz();
    DecompressedLaz(const DecompressedLaz&) = delete;
    DecompressedLaz& operator=(const DecompressedLaz&) = delete;

    const std::filesystem::path& las_path() const { return las_; }

  private:
    void convert(const std::filesystem::path& laz, const LazConverter& converter,
                 const std::filesystem::path& node) const;

    std::filesystem::path dir_, las_;
};

}  // namespace photongate::products
