// What an interrupted process leaves behind. Every output is written as PATH.partial and renamed
// when complete, so a killed process never leaves a file that looks complete; with
// install_interrupt_cleanup() (the photongate binary's main) SIGINT, SIGTERM and SIGHUP also
// remove the partial files being written, so an interrupted run leaves no litter either (a
// cube.h5.partial can be gigabytes). The handler then ends the process with the signal's
// default action, so the shell sees "killed by SIGINT" (exit status 128 + 2).
//
// A writer registers its partial file for as long as it writes it (PartialFile, RAII). The
// registry is a fixed table of kMaxPartialFiles paths, safe to read from a signal handler; a
// writer beyond that is not registered (its partial file is left, still never mistaken for a
// complete one).
#pragma once

#include <filesystem>
#include <string>

namespace photongate {

inline constexpr int kMaxPartialFiles = 256;

class PartialFile {
  public:
    // Registers `path` (the .partial file itself) for removal on an interrupt.
    explicit PartialFile(const std::filesystem::path& path);
    // Unregisters it; the file is not touched (it has been renamed or removed by then).
    ~PartialFile();
    PartialFile(const PartialFile&) = delete;
    PartialFile& operator=(const PartialFile&) = delete;

  private:
    int slot_ = -1;  // -1: the table was full, or the path too long
};

// Installs the SIGINT, SIGTERM and SIGHUP handler that removes the registered partial files,
// writes "interrupted by SIGINT: removed N partial file(s)" to stderr and re-raises the signal
// with its default action. A signal the process inherited as ignored (nohup) is left ignored.
// Call once, from the main thread, before any work.
void install_interrupt_cleanup();

// What an interrupt keeps for later (a resume journal): while an InterruptNote lives, the
// handler's message ends with `note` (e.g. "the finished pulses are kept in X.resume: ...")
// instead of saying that nothing of the interrupted stage was kept. One note at a time; a second
// is not registered while the first lives.
class InterruptNote {
  public:
    explicit InterruptNote(const std::string& note);
    ~InterruptNote();
    InterruptNote(const InterruptNote&) = delete;
    InterruptNote& operator=(const InterruptNote&) = delete;

  private:
    bool registered_ = false;
};

// Partial files registered now (for tests).
int registered_partial_files();

}  // namespace photongate
