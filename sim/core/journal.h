// A resume journal: OUTPUT.resume beside a stage's output holds every record (a pulse) the
// stage has finished, appended with one write(2) a record as its in-order writer takes it, so a
// run stopped by SIGINT/SIGTERM, or killed (-9), keeps every record that reached the writer.
// The stage's --resume replays the journal into a new output and computes the rest: the
// records depend only on the inputs and their index, and the writers only on the records in
// order, so the output is byte-identical to one written in one go. The journal is removed when
// the output is complete; a run that fails (an error, a full disk) keeps it as a signal does.
//
// Frames (also the MPI spool's, sim/pulse_spool.h): an 8-byte tag, the payload's byte count
// (u64) and CRC-32 (u32), the payload. A journal is "PGJRNL01", a frame "PGJHEAD1" (payload:
// the record count of the run, then the software version and the inputs' identity, each a u64
// length and its bytes), then one frame a record, record 0 first. A reader keeps the frames up
// to the first torn or damaged one (what a killed writer leaves) and cuts the file there.
// Native byte order: a journal is scratch for the machine that wrote it.
#pragma once

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/core/interrupt.h"

namespace photongate {

// Starts a frame with `tag` at the end of `out`; returns where it starts, for end_frame.
size_t begin_frame(std::vector<char>& out, const char (&tag)[9]);
// Fills in the byte count and CRC of the frame begun at `head` (its payload: what follows).
void end_frame(std::vector<char>& out, size_t head);
inline void put_bytes(std::vector<char>& out, const void* data, size_t bytes) {
    const char* p = static_cast<const char*>(data);
    out.insert(out.end(), p, p + bytes);
}

// Reads a payload back, field by field; `ok()` is false once a read ran past its end.
class PayloadReader {
  public:
    explicit PayloadReader(const std::vector<char>& payload) : p_(payload) {}
    void get(void* data, size_t bytes) {
        if (!ok() || bytes > p_.size() - at_) {  // once past the end, every read fails
            at_ = p_.size() + 1;
            return;
        }
        if (bytes) std::memcpy(data, p_.data() + at_, bytes);
        at_ += bytes;
    }
    template <class T>
    void get(T& v) {
        get(&v, sizeof v);
    }
    size_t left() const { return ok() ? p_.size() - at_ : 0; }
    bool ok() const { return at_ <= p_.size(); }
    bool done() const { return at_ == p_.size(); }

  private:
    const std::vector<char>& p_;
    size_t at_ = 0;
};

enum class FrameRead {
    kFrame,  // a whole frame whose CRC matches
    kTorn,   // fewer bytes than a frame, a byte count above `max_payload`, or a CRC mismatch
};
// Reads the frame at `f`'s position: its tag into `tag`, its payload into `payload`.
FrameRead read_frame(std::FILE* f, char (&tag)[8], std::vector<char>& payload,
                     uint64_t max_payload);

// What a run does with a resume journal it finds at its start.
enum class ResumeMode {
    kStartOver,       // replace it (a run without --resume)
    kContinue,        // continue it; one of another key is an InputError saying what differs
    kContinueIfSame,  // continue it if its key is this run's, else replace it (photongate run)
};

// What a journal must match to be resumed: the same program and the same inputs give the same
// records. A journal already at OUTPUT.resume when a run starts without --resume is refused by
// the commands unless --overwrite (check_resume_journal in apps/command.h).
struct JournalKey {
    std::string software_version;
    std::string inputs;  // e.g. the resolved scene config; the cube's identity and the detector's
    uint64_t records = 0;
};

// Not thread-safe: one journal, written by a stage's in-order writer.
// The identity of the files a run reads (DEMs, meshes, trajectories, a cube): path, device,
// inode, size and modification time of each, so that a file changed in place or replaced
// changes a journal's key without hashing gigabytes.
std::string files_identity(const std::vector<std::filesystem::path>& files);

class ResumeJournal {
  public:
    // The journal of `output` (OUTPUT.resume), whose records are frames tagged `tag` whose
    // payload begins with the record's index (u64; a PulseRecord does): an existing one is
    // continued (cut after its last whole frame of the right tag and index) or replaced as
    // `mode` says; with none there, a new one is started. The payloads are decoded once, by
    // the caller's replay. `command` names what resumes it, for the interrupt message.
    ResumeJournal(const std::filesystem::path& output, JournalKey key, ResumeMode mode,
                  const char (&tag)[9], const std::string& command);
    // Closes the journal. Unless complete() removed it, it stays, whatever ended the run (a
    // full disk, an error, a signal, kill -9), and the log says so: --resume continues it. A
    // journal that holds no finished record is removed (there is nothing to resume).
    ~ResumeJournal();
    ResumeJournal(const ResumeJournal&) = delete;
    ResumeJournal& operator=(const ResumeJournal&) = delete;

    const std::filesystem::path& path() const { return path_; }
    // Records the journal held when opened (0 for a new one): the run continues at this index.
    uint64_t resumed() const { return resumed_; }
    // What was found, for the log ("continuing after N", "replaced ..."); empty: nothing.
    const std::string& opened_note() const { return note_; }
    // Calls `each` with every record the journal held, in order.
    void replay(const std::function<void(const std::vector<char>& payload, uint64_t index)>& each);
    // Appends the next record: a frame made by begin_frame/end_frame with this journal's tag.
    void append(const std::vector<char>& frame);
    // The output is complete (renamed into place): removes the journal.
    void complete();

  private:
    void write_all(const char* data, size_t bytes);
    std::filesystem::path path_;
    char tag_[8];
    int fd_ = -1;
    uint64_t resumed_ = 0, appended_ = 0;
    uint64_t header_end_ = 0;  // file offset of the first record frame
    std::string note_;
    std::optional<InterruptNote> interrupt_note_;
};

}  // namespace photongate
