// Small text files (JSON reports, manifests, sidecars, CSV) written so a reader never sees half of
// one: PATH.partial is written and flushed, then renamed to PATH.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace photongate {

// Throws InputError naming the file if it cannot be written or renamed into place.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

// The whole file, or nullopt if it cannot be opened.
std::optional<std::string> read_text(const std::filesystem::path& path);

}  // namespace photongate
