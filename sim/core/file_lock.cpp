#include "sim/core/file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "sim/core/error.h"

namespace photongate {

FileLock::FileLock(const std::filesystem::path& lock_file, const std::string& output,
                   bool remove_when_done)
    : path_(lock_file), remove_(remove_when_done) {
    for (int attempt = 0; attempt < 16; ++attempt) {
        fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd_ < 0) {
            const int err = errno;
            // Say what the user can act on: the output's directory, not our lock file.
            const std::filesystem::path parent =
                path_.parent_path().empty() ? "." : path_.parent_path();
            std::error_code ec;
            if (err == ENOENT && !std::filesystem::is_directory(parent, ec))
                throw InputError(output, "cannot write it: the output directory " +
                                             parent.string() + " does not exist");
            throw InputError(output, "cannot write it: cannot create " + path_.string() + " in " +
                                         parent.string() + ": " + std::strerror(err));
        }
        if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
            ::close(fd_);
            fd_ = -1;
            throw InputError(output, "another photongate process is writing it (" + path_.string() +
                                         " is locked); wait for it or write elsewhere");
        }
        // The lock holds only if the name still refers to the file locked: a holder that was
        // finishing may have removed it in between (then lock the new one).
        struct stat by_fd {
        }, by_name{};
        if (::fstat(fd_, &by_fd) == 0 && ::stat(path_.c_str(), &by_name) == 0 &&
            by_fd.st_ino == by_name.st_ino && by_fd.st_dev == by_name.st_dev)
            return;
        ::close(fd_);
        fd_ = -1;
    }
    throw InputError(path_.string(), "cannot take the lock (the lock file keeps being replaced)");
}

FileLock::~FileLock() {
    if (fd_ < 0) return;
    if (remove_) ::unlink(path_.c_str());  // while still holding it (see the constructor)
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
}

}  // namespace photongate
