// The resume journal (sim/core/journal.h): what a killed writer leaves is read back up to its
// last whole record, whatever its tail; a journal of other inputs or another program is refused
// or replaced as the mode says; a finished or failed run leaves none.
#include "sim/core/journal.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "sim/core/error.h"

namespace photongate {
namespace {

namespace fs = std::filesystem;
constexpr char kTag[9] = "PGTESTR1";

const JournalKey kKey{"test 1.0", "inputs A", 100};

std::vector<char> record(uint64_t index) {
    std::vector<char> out;
    const size_t head = begin_frame(out, kTag);
    put_bytes(out, &index, sizeof index);
    for (uint64_t k = 0; k < index % 7; ++k) put_bytes(out, &k, sizeof k);  // lengths differ
    end_frame(out, head);
    return out;
}

bool accept(const std::vector<char>& payload, uint64_t index) {
    PayloadReader in(payload);
    uint64_t got = 0;
    in.get(got);
    return in.ok() && got == index && payload.size() == 8 * (1 + index % 7);
}

ResumeJournal open(const fs::path& out, ResumeMode mode, const JournalKey& key = kKey) {
    return ResumeJournal(out, key, mode, kTag, "test --resume");
}

// Writes `n` records in a child process that then ends without unwinding (as kill -9 would).
void write_and_die(const fs::path& out, uint64_t n) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ResumeJournal j = open(out, ResumeMode::kStartOver);
        for (uint64_t i = 0; i < n; ++i) j.append(record(i));
        _exit(0);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

fs::path scratch(const std::string& name) {
    const fs::path d =
        fs::temp_directory_path() / ("photongate_journal_" + std::to_string(getpid()));
    fs::create_directories(d);
    fs::remove(d / (name + ".resume"));
    return d / name;
}

TEST(ResumeJournal, KeepsEveryRecordAKilledWriterWroteAndContinuesAfterThem) {
    const fs::path out = scratch("whole");
    write_and_die(out, 40);
    ResumeJournal j = open(out, ResumeMode::kContinue);
    EXPECT_EQ(j.resumed(), 40u);
    EXPECT_NE(j.opened_note().find("continuing after the 40 finished pulse"), std::string::npos);
    uint64_t seen = 0;
    j.replay([&](const std::vector<char>& payload, uint64_t i) {
        EXPECT_EQ(i, seen);
        EXPECT_TRUE(accept(payload, i));
        ++seen;
    });
    EXPECT_EQ(seen, 40u);
}

TEST(ResumeJournal, AContinuedJournalIsWholeForTheNextResume) {
    const fs::path out = scratch("continued");
    write_and_die(out, 40);
    const pid_t pid = fork();  // continue it in a process that is killed in turn
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ResumeJournal j = open(out, ResumeMode::kContinue);
        if (j.resumed() != 40) _exit(3);
        for (uint64_t i = 40; i < 55; ++i) j.append(record(i));
        _exit(0);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the child resumed another count";
    ResumeJournal j = open(out, ResumeMode::kContinue);
    EXPECT_EQ(j.resumed(), 55u);
    uint64_t seen = 0;
    j.replay([&](const std::vector<char>& payload, uint64_t i) {
        EXPECT_TRUE(accept(payload, i)) << i;
        ++seen;
    });
    EXPECT_EQ(seen, 55u);
}

TEST(ResumeJournal, ATornOrDamagedTailEndsItAtTheLastWholeRecord) {
    const fs::path out = scratch("torn");
    write_and_die(out, 30);
    const fs::path file = out.string() + ".resume";
    const uintmax_t size = fs::file_size(file);
    // The last record cut by 3 bytes: 29 whole records, and the file cut back to them.
    fs::resize_file(file, size - 3);
    {
        ResumeJournal j = open(out, ResumeMode::kContinue);
        EXPECT_EQ(j.resumed(), 29u);
        j.append(record(29));  // the continuation lands right after record 28
    }
    EXPECT_EQ(open(out, ResumeMode::kContinue).resumed(), 30u);
    write_and_die(out, 30);
    // A flipped byte inside record 10's payload: its CRC fails, records 0–9 remain.
    {
        size_t at = 8;  // magic
        std::ifstream in(file, std::ios::binary);
        std::vector<char> all((std::istreambuf_iterator<char>(in)), {});
        uint64_t len = 0;
        std::memcpy(&len, all.data() + at + 8, 8);
        at += 20 + len;  // the header frame
        for (int k = 0; k < 10; ++k) {
            std::memcpy(&len, all.data() + at + 8, 8);
            at += 20 + len;
        }
        all[at + 20] ^= 0x40;  // record 10's first payload byte
        std::ofstream(file, std::ios::binary | std::ios::trunc).write(all.data(), all.size());
    }
    ResumeJournal j = open(out, ResumeMode::kContinue);
    EXPECT_EQ(j.resumed(), 10u);
}

TEST(ResumeJournal, OtherInputsOrAnotherProgramAreRefusedOrReplacedAsTheModeSays) {
    const fs::path out = scratch("key");
    write_and_die(out, 5);
    JournalKey other = kKey;
    other.inputs = "inputs B";
    try {
        open(out, ResumeMode::kContinue, other);
        ADD_FAILURE() << "a journal of other inputs was continued";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("of other inputs"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(out.string() + ".resume"), std::string::npos);
    }
    EXPECT_TRUE(fs::exists(out.string() + ".resume")) << "a refused resume removed the journal";
    JournalKey newer = kKey;
    newer.software_version = "test 1.1";
    try {
        open(out, ResumeMode::kContinue, newer);
        ADD_FAILURE() << "another program's journal was continued";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("written by photongate test 1.0"), std::string::npos)
            << e.what();
    }
    {
        ResumeJournal j = open(out, ResumeMode::kContinueIfSame, other);
        EXPECT_EQ(j.resumed(), 0u);
        EXPECT_NE(j.opened_note().find("replaced"), std::string::npos);
    }
    write_and_die(out, 5);
    ResumeJournal j = open(out, ResumeMode::kStartOver);
    EXPECT_EQ(j.resumed(), 0u);
    EXPECT_NE(j.opened_note().find("replaced the resume journal"), std::string::npos);
}

TEST(ResumeJournal, ACompleteRunLeavesNoneAndAFailedOneKeepsItsPulses) {
    const fs::path out = scratch("done");
    {
        ResumeJournal j = open(out, ResumeMode::kStartOver);
        j.append(record(0));
        EXPECT_TRUE(fs::exists(j.path()));
        j.complete();
        EXPECT_FALSE(fs::exists(j.path()));
    }
    {
        ResumeJournal j = open(out, ResumeMode::kStartOver);
        j.append(record(0));
        j.append(record(1));
    }  // destroyed without complete(): an error unwound the run, which --resume continues
    EXPECT_EQ(open(out, ResumeMode::kContinue).resumed(), 2u);
    // No journal: --resume starts from record 0.
    fs::remove(out.string() + ".resume");
    ResumeJournal j = open(out, ResumeMode::kContinue);
    EXPECT_EQ(j.resumed(), 0u);
    EXPECT_TRUE(j.opened_note().empty());
}

// A run that fails before its first record (a bad input found at pulse 0) has nothing to resume:
// it leaves no journal, so the next run needs neither --resume nor --overwrite. One resumed
// and failing again keeps what it held.
TEST(ResumeJournal, AFailedRunWithNoFinishedRecordLeavesNone) {
    const fs::path out = scratch("empty");
    { ResumeJournal j = open(out, ResumeMode::kStartOver); }
    EXPECT_FALSE(fs::exists(out.string() + ".resume"));
    {
        ResumeJournal j = open(out, ResumeMode::kStartOver);
        j.append(record(0));
    }
    { ResumeJournal j = open(out, ResumeMode::kContinue); }  // resumed 1, appended none
    EXPECT_EQ(open(out, ResumeMode::kContinue).resumed(), 1u);
}

}  // namespace
}  // namespace photongate
