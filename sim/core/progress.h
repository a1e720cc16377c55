// Progress of a long run, counted in units of work (pulses, tiles). Workers call advance() from
// any thread (one atomic add); the bar on stderr is redrawn at most once a second, and only when
// stderr is a terminal and the run is not --quiet. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace photongate {

class Progress {
  public:
    // A Progress that shows nothing (library callers, tests).
    Progress() = default;
    Progress(std::string stage, std::string unit, uint64_t total, bool enabled);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void advance(uint64_t n = 1);
    uint64_t done() const { return done_.load(std::memory_order_relaxed); }
    // Clears the bar line (call before printing the stage summary).
    void finish();

  private:
    void redraw(uint64_t done);
    std::string stage_, unit_;
    uint64_t total_ = 0;
    bool enabled_ = false;
    std::atomic<uint64_t> done_{0};
    std::atomic<int64_t> next_draw_ns_{0};
    std::chrono::steady_clock::time_point start_{std::chrono::steady_clock::now()};
    std::mutex draw_mutex_;
    bool drawn_ = false;
};

// True when stderr is an interactive terminal.
bool stderr_is_tty();

}  // namespace photongate
