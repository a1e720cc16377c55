// Logging to stderr (and optionally a file). Levels error, warn, info, debug, trace; every line
// begins with the stage name. Thread-safe. Never call it per photon or per bin.
#pragma once

#include <fmt/format.h>

#include <string>
#include <string_view>

#include "sim/core/enum_names.h"

namespace photongate::log {

enum class Level { kTrace = 0, kDebug, kInfo, kWarn, kError, kOff };
inline constexpr EnumNames<Level, 6> kLevelNames{
    {"trace", "debug", "info", "warn", "error", "off"}};

// Configures the process-wide logger (apps/ does this once from --log-level/--log-file/--quiet).
void configure(Level level, const std::string& log_file = "");
Level parse_level(std::string_view name);  // throws UsageError on an unknown name
bool enabled(Level level);
void write(Level level, std::string_view stage, const std::string& message);
// Prints a warning only the first time `key` is seen (suspicious-but-valid config, per run).
void warn_once(std::string_view stage, const std::string& key, const std::string& message);

template <class... A>
void info(std::string_view stage, fmt::format_string<A...> f, A&&... a) {
    if (enabled(Level::kInfo)) write(Level::kInfo, stage, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void warn(std::string_view stage, fmt::format_string<A...> f, A&&... a) {
    if (enabled(Level::kWarn)) write(Level::kWarn, stage, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void debug(std::string_view stage, fmt::format_string<A...> f, A&&... a) {
    if (enabled(Level::kDebug)) write(Level::kDebug, stage, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void error(std::string_view stage, fmt::format_string<A...> f, A&&... a) {
    if (enabled(Level::kError)) write(Level::kError, stage, fmt::format(f, std::forward<A>(a)...));
}

}  // namespace photongate::log
