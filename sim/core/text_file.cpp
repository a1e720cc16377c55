#include "sim/core/text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "sim/core/error.h"
#include "sim/core/interrupt.h"

namespace photongate {

void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
    const std::filesystem::path partial = path.string() + ".partial";
    const PartialFile guard(partial);
    {
        errno = 0;  // an open failure (EACCES, ENOENT) sets it too
        std::ofstream f(partial, std::ios::binary | std::ios::trunc);
        f << text;
        if (!f.flush()) {
            const int err = errno;
            f.close();
            std::error_code ec;
            std::filesystem::remove(partial, ec);
            throw InputError(partial.string(),
                             err ? std::string("cannot write: ") + std::strerror(err)
                                 : std::string("cannot write"));
        }
    }
    std::error_code ec;
    std::filesystem::rename(partial, path, ec);
    if (ec) {
        std::error_code ignored;
        std::filesystem::remove(partial, ignored);
        throw InputError(path.string(),
                         "cannot rename " + partial.string() + " into place: " + ec.message());
    }
}

std::optional<std::string> read_text(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return std::nullopt;
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace photongate
