#include "sim/core/log.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <mutex>
#include <set>

#include "sim/core/error.h"

namespace photongate::log {
namespace {

std::atomic<int> g_level{int(Level::kInfo)};
std::mutex g_mutex;
std::shared_ptr<spdlog::logger> g_logger;
std::set<std::string> g_warned;

spdlog::logger& logger() {
    std::lock_guard lock(g_mutex);
    if (!g_logger) {
        g_logger = std::make_shared<spdlog::logger>(
            "photongate", std::make_shared<spdlog::sinks::stderr_sink_mt>());
        g_logger->set_pattern("%v");
        g_logger->set_level(spdlog::level::trace);
    }
    return *g_logger;
}

}  // namespace

void configure(Level level, const std::string& log_file) {
    g_level = int(level);
    std::vector<spdlog::sink_ptr> sinks{std::make_shared<spdlog::sinks::stderr_sink_mt>()};
    if (!log_file.empty()) {
        try {
            sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(log_file, true));
        } catch (const spdlog::spdlog_ex& e) {
            throw InputError(log_file, std::string("cannot open log file: ") + e.what());
        }
    }
    auto l = std::make_shared<spdlog::logger>("photongate", sinks.begin(), sinks.end());
    l->set_pattern("%v");
    l->set_level(spdlog::level::trace);
    std::lock_guard lock(g_mutex);
    g_logger = l;
}

Level parse_level(std::string_view name) {
    if (const std::optional<Level> l = kLevelNames.parse(name)) return *l;
    throw UsageError(fmt::format("--log-level {}: must be {}", name, kLevelNames.listed()));
}

bool enabled(Level level) {
    return int(level) >= g_level.load(std::memory_order_relaxed);
}

void write(Level level, std::string_view stage, const std::string& message) {
    logger().log(spdlog::level::info, "{} {}: {}", stage, kLevelNames.name(level), message);
}

void warn_once(std::string_view stage, const std::string& key, const std::string& message) {
    {
        std::lock_guard lock(g_mutex);
        if (!g_warned.insert(key).second) return;
    }
    if (enabled(Level::kWarn)) write(Level::kWarn, stage, message);
}

}  // namespace photongate::log
