// An exclusive advisory lock (flock) on a lock file, held for the life of the object: two
// photongate processes writing the same output would overwrite each other's partial file and
// one of them would then rename a corrupt file into place. Non-blocking: a lock held elsewhere
// is an InputError naming the output, at once.
#pragma once

#include <filesystem>
#include <string>

namespace photongate {

class FileLock {
  public:
    // Locks `lock_file` (created if missing) on behalf of `output` (named in the message).
    // With remove_when_done the lock file is deleted on release (a lock next to a standalone
    // command's output); a run directory keeps its .lock.
    FileLock(const std::filesystem::path& lock_file, const std::string& output,
             bool remove_when_done);
    ~FileLock();
    FileLock(const FileLock&) = delete;
    FileLock& operator=(const FileLock&) = delete;

    // The lock of a standalone command's output file: OUTPUT.lock, removed when done.
    static FileLock for_output(const std::filesystem::path& output) {
        return FileLock(output.string() + ".lock", output.string(), true);
    }

  private:
    std::filesystem::path path_;
    int fd_ = -1;
    bool remove_ = false;
};

}  // namespace photongate
