#include "sim/core/interrupt.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>

namespace photongate {
namespace {

constexpr size_t kMaxPath = 4096;

// A slot is free (0), being filled (1) or holds a registered path (2). The handler reads only
// slots in state 2; their paths live in static storage, so nothing it reads is ever freed.
// `generation` changes at every registration, so the handler can tell a path it copied while
// the slot was being reused from a registered one.
struct Slot {
    std::atomic<int> state{0};
    std::atomic<uint32_t> generation{0};
    char path[kMaxPath];
};
Slot g_slots[kMaxPartialFiles];

// The one InterruptNote: 0 free, 1 being filled or emptied, 2 registered.
std::atomic<int> g_note_state{0};
char g_note[kMaxPath];

// Async-signal-safe: write(2) of a string and of a small number.
void say(const char* s) {
    const ssize_t n = ::write(STDERR_FILENO, s, std::strlen(s));
    (void)n;
}
void say_number(int v) {
    char buf[16];
    int i = sizeof buf;
    buf[--i] = '\0';
    do buf[--i] = char('0' + v % 10), v /= 10;
    while (v > 0 && i > 0);
    say(buf + i);
}

const char* signal_name(int sig) {
    switch (sig) {
        case SIGINT:
            return "SIGINT";
        case SIGTERM:
            return "SIGTERM";
        case SIGHUP:
            return "SIGHUP";
    }
    return "a signal";
}

extern "C" void on_interrupt(int sig) {
    int removed = 0;
    static char copy[kMaxPath];  // one handler at a time: the signals are masked while it runs
    for (Slot& s : g_slots) {
        if (s.state.load(std::memory_order_acquire) != 2) continue;
        const uint32_t gen = s.generation.load(std::memory_order_acquire);
        std::memcpy(copy, s.path, kMaxPath);
        copy[kMaxPath - 1] = '\0';
        // Unlink only a path that was registered the whole time it was copied.
        if (s.state.load(std::memory_order_acquire) == 2 &&
            s.generation.load(std::memory_order_acquire) == gen && ::unlink(copy) == 0)
            ++removed;
    }
    say("\ninterrupted by ");
    say(signal_name(sig));
    say(": removed ");
    say_number(removed);
    say(" partial file(s); ");
    if (g_note_state.load(std::memory_order_acquire) == 2)
        say(g_note);
    else
        say("no output of the interrupted stage was completed");
    say("\n");
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

}  // namespace

PartialFile::PartialFile(const std::filesystem::path& path) {
    const std::string& p = path.native();
    if (p.size() >= kMaxPath) return;
    for (int i = 0; i < kMaxPartialFiles; ++i) {
        int free_state = 0;
        if (!g_slots[i].state.compare_exchange_strong(free_state, 1, std::memory_order_acq_rel))
            continue;
        g_slots[i].generation.fetch_add(1, std::memory_order_acq_rel);
        std::memcpy(g_slots[i].path, p.c_str(), p.size() + 1);
        g_slots[i].generation.fetch_add(1, std::memory_order_acq_rel);
        g_slots[i].state.store(2, std::memory_order_release);
        slot_ = i;
        return;
    }
}

PartialFile::~PartialFile() {
    if (slot_ >= 0) g_slots[slot_].state.store(0, std::memory_order_release);
}

void install_interrupt_cleanup() {
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    // The three are blocked while the handler runs: a second signal waits for the first's
    // clean-up (and then finds the default action).
    sigemptyset(&sa.sa_mask);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, sig);
    sa.sa_flags = 0;
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        // A signal the process inherited as ignored (nohup, a background job's SIGINT) stays
        // ignored.
        struct sigaction old {};
        if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        sigaction(sig, &sa, nullptr);
    }
}

InterruptNote::InterruptNote(const std::string& note) {
    if (note.size() >= kMaxPath) return;
    int free_state = 0;
    if (!g_note_state.compare_exchange_strong(free_state, 1, std::memory_order_acq_rel)) return;
    std::memcpy(g_note, note.c_str(), note.size() + 1);
    g_note_state.store(2, std::memory_order_release);
    registered_ = true;
}

InterruptNote::~InterruptNote() {
    if (registered_) g_note_state.store(0, std::memory_order_release);
}

int registered_partial_files() {
    int n = 0;
    for (const Slot& s : g_slots) n += s.state.load(std::memory_order_acquire) == 2;
    return n;
}

}  // namespace photongate
