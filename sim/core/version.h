// The program's version, "MAJOR.MINOR.PATCH+COMMIT" (written into every cube and detections
// file), and a fingerprint of this build. One translation unit holds them, so a new commit
// recompiles that file alone.
#pragma once

#include <string>

namespace photongate {

const char* software_version();

// The version, and the size and modification time of the file holding this code (the
// photongate binary, or the Python module): it changes with every rebuild, also of uncommitted
// changes, which the version alone does not show. Part of a resume journal's key.
std::string build_fingerprint();

}  // namespace photongate
