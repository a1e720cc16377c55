#include "sim/core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

namespace photongate {

bool stderr_is_tty() {
    return ::isatty(STDERR_FILENO) == 1;
}

Progress::Progress(std::string stage, std::string unit, uint64_t total, bool enabled)
    : stage_(std::move(stage)),
      unit_(std::move(unit)),
      total_(total),
      enabled_(enabled && stderr_is_tty()) {}

Progress::~Progress() {
    finish();
}

void Progress::advance(uint64_t n) {
    const uint64_t d = done_.fetch_add(n, std::memory_order_relaxed) + n;
    if (!enabled_) return;
    const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::steady_clock::now() - start_)
                            .count();
    int64_t next = next_draw_ns_.load(std::memory_order_relaxed);
    if (now < next && d < total_) return;
    if (!next_draw_ns_.compare_exchange_strong(next, now + 1'000'000'000)) return;
    redraw(d);
}

void Progress::redraw(uint64_t d) {
    std::lock_guard lock(draw_mutex_);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double frac = total_ ? double(d) / double(total_) : 0.0;
    const int width = 30, filled = int(frac * width);
    const double rate = secs > 0 ? d / secs : 0.0;
    const double eta = rate > 0 ? (total_ - d) / rate : 0.0;
    std::string bar(filled, '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %llu/%llu %s  %.1f %s/s  eta %.0f s ", stage_.c_str(),
                 bar.c_str(), (unsigned long long)d, (unsigned long long)total_, unit_.c_str(),
                 rate, unit_.c_str(), eta);
    std::fflush(stderr);
    drawn_ = true;
}

void Progress::finish() {
    std::lock_guard lock(draw_mutex_);
    if (drawn_) {
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
        drawn_ = false;
    }
}

}  // namespace photongate
