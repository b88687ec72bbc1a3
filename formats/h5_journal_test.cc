#include "formats/h5_journal.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "formats/h5_file.h"
#include "tests/test_support.h"

namespace superncn::h5 {
namespace {

// Entry `name`: a group holding a dataset of `n` floats and, written last, a "complete" attribute.
void WriteEntry(hid_t file, const std::string& name, size_t n) {
  const Handle g = OpenOrCreateGroups(file, name);
  std::vector<float> values(n);
  for (size_t i = 0; i < n; ++i) values[i] = static_cast<float>(i);
  WriteDataset(g.get(), "values", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {n}, values.data());
  WriteStringAttribute(g.get(), "complete", "1");
}

std::string MakeFileWithOneEntry(const testing::TempDir& dir) {
  const std::string path = dir.File("file.h5");
  SilenceErrors silence;
  const Handle file = CreateFile(path);
  WriteEntry(file.get(), "a", 100);
  return path;
}

// Every entry of the file, each read whole (its dataset and its mark): throws when the file or an entry is damaged.
std::vector<std::string> ReadEveryEntry(const std::string& path) {
  SilenceErrors silence;
  const Handle file = OpenFile(path, /*writable=*/false);
  std::vector<std::string> names;
  for (const std::string& name : ChildNames(file.get())) {
    const Handle g = OpenGroup(file.get(), name);
    if (!g.ok()) throw InputFileError(path + ":/" + name + ": cannot be opened");
    if (ReadStringAttribute(g.get(), "complete") != "1") continue;  // unfinished: the stages drop these
    std::vector<hsize_t> dims;
    ReadDataset<float>(g.get(), "values", H5T_NATIVE_FLOAT, path + ":/" + name, &dims);
    names.push_back(name);
  }
  return names;
}

// A writer in a child process: `entries` new entries of n floats flushed into the file, then killed before it
// closes it. Returns whether it died by the kill.
bool KillAWriterAfterItsFlush(const std::string& path, int entries, size_t n) {
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    SilenceErrors silence;
    const Handle file = OpenFile(path, /*writable=*/true);
    for (int i = 0; i < entries; ++i) WriteEntry(file.get(), "b/" + std::to_string(i), n);
    H5Fflush(file.get(), H5F_SCOPE_GLOBAL);
    raise(SIGKILL);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFSIGNALED(status);
}

TEST(Journal, AWriterKilledAfterItsFlushIsRolledBackToItsLastClose) {
  testing::TempDir dir;
  const std::string path = MakeFileWithOneEntry(dir);
  const std::string committed = testing::ReadFileBytes(path);
  ASSERT_TRUE(KillAWriterAfterItsFlush(path, 20, 5000));
  ASSERT_TRUE(std::filesystem::exists(JournalPathOf(path)));
  EXPECT_NE(testing::ReadFileBytes(path), committed) << "the flush changed the file";
  EXPECT_EQ(ReadEveryEntry(path), std::vector<std::string>{"a"});
  EXPECT_FALSE(std::filesystem::exists(JournalPathOf(path)));
  EXPECT_EQ(testing::ReadFileBytes(path), committed);
}

TEST(Journal, ClosingCommitsAndLeavesNoJournal) {
  testing::TempDir dir;
  const std::string path = MakeFileWithOneEntry(dir);
  const std::string before = testing::ReadFileBytes(path);
  {
    SilenceErrors silence;
    const Handle file = OpenFile(path, /*writable=*/true);
    WriteEntry(file.get(), "b", 100);
    EXPECT_TRUE(std::filesystem::exists(JournalPathOf(path))) << "old bytes are journaled while the file is open";
  }
  EXPECT_FALSE(std::filesystem::exists(JournalPathOf(path)));
  EXPECT_NE(testing::ReadFileBytes(path), before);
  EXPECT_EQ(ReadEveryEntry(path), (std::vector<std::string>{"a", "b"}));
}

// A writer that adds entries one by one (open, write, flush, close: as the stages do), killed at random moments:
// the file always opens and holds whole entries, a prefix of those written.
TEST(Journal, KillsAtRandomMomentsAlwaysLeaveAFileThatOpensWithWholeEntries) {
  std::mt19937 rng(5);
  for (int round = 0; round < 12; ++round) {
    testing::TempDir dir;
    const std::string path = MakeFileWithOneEntry(dir);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      SilenceErrors silence;
      for (int i = 0; i < 100000; ++i) {
        const Handle file = OpenFile(path, /*writable=*/true);
        WriteEntry(file.get(), "e" + std::to_string(i), 2000 + 500 * (i % 7));
        H5Fflush(file.get(), H5F_SCOPE_GLOBAL);
      }
      _exit(0);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(20000, 150000)(rng)));
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    std::vector<std::string> names;
    ASSERT_NO_THROW(names = ReadEveryEntry(path)) << "round " << round;
    ASSERT_GE(names.size(), 1u);
    size_t written = 0;
    for (const auto& name : names) written += name != "a";
    for (size_t i = 0; i < written; ++i) {
      EXPECT_NE(std::find(names.begin(), names.end(), "e" + std::to_string(i)), names.end())
          << "round " << round << ": entry " << i << " of " << written;
    }
  }
}

// A record appended for an overwrite, bytes and length plausible, whose checksum does not hold: what a machine crash
// leaves of an append that was never synced (the overwrite it preceded never happened). The rollback stops there.
// A version-1 journal (no checksums; left by a build of before the syncs) still rolls back.
TEST(Journal, ACrashsUnsyncedTailIsNeverAppliedAndAnOlderJournalRollsBack) {
  testing::TempDir dir;
  const std::string path = MakeFileWithOneEntry(dir);
  const std::string committed = testing::ReadFileBytes(path);
  ASSERT_TRUE(KillAWriterAfterItsFlush(path, 5, 3000));
  ASSERT_TRUE(std::filesystem::exists(JournalPathOf(path)));
  // Aimed at entry a's values, which no overwrite touches (so no older record restores them after it).
  const std::vector<float> values = {10, 11, 12, 13};
  const size_t at = committed.find(std::string(reinterpret_cast<const char*>(values.data()), 16));
  ASSERT_NE(at, std::string::npos);
  {
    std::ofstream tail(JournalPathOf(path), std::ios::binary | std::ios::app);
    const uint64_t offset = at, length = 16, not_its_checksum = 12345;
    tail.write(reinterpret_cast<const char*>(&offset), 8).write(reinterpret_cast<const char*>(&length), 8);
    tail << std::string(length, 'X');
    tail.write(reinterpret_cast<const char*>(&not_its_checksum), 8);
  }
  EXPECT_EQ(ReadEveryEntry(path), std::vector<std::string>{"a"});
  EXPECT_EQ(testing::ReadFileBytes(path), committed);

  std::string changed = committed;
  std::fill(changed.begin(), changed.begin() + 32, 'Y');
  std::ofstream(path, std::ios::binary) << changed;
  {
    std::ofstream journal(JournalPathOf(path), std::ios::binary);
    const uint64_t size = committed.size(), offset = 0, length = 32;
    journal << "SNCNJRN1";
    journal.write(reinterpret_cast<const char*>(&size), 8);
    journal.write(reinterpret_cast<const char*>(&offset), 8).write(reinterpret_cast<const char*>(&length), 8);
    journal << committed.substr(0, 32);
  }
  EXPECT_TRUE(RollBackInterruptedWrite(path));
  EXPECT_EQ(testing::ReadFileBytes(path), committed);
}

TEST(Journal, AJournalOfAFileItsWriterHoldsOrOfAnotherToolIsRefusedByName) {
  testing::TempDir dir;
  const std::string path = MakeFileWithOneEntry(dir);
  std::ofstream(JournalPathOf(path)) << "SNCNJRN1";  // a header cut short: nothing was changed yet
  const int fd = open(path.c_str(), O_RDONLY);
  ASSERT_TRUE(fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) == 0);
  EXPECT_NE(testing::ErrorOf([&] { RollBackInterruptedWrite(path); }).find("being written by another process"),
            std::string::npos);
  close(fd);
  EXPECT_TRUE(RollBackInterruptedWrite(path));
  EXPECT_FALSE(std::filesystem::exists(JournalPathOf(path)));
  EXPECT_FALSE(RollBackInterruptedWrite(path));
  std::ofstream(JournalPathOf(path)) << "not a journal";
  const std::string before = testing::ReadFileBytes(path);
  EXPECT_NE(testing::ErrorOf([&] { OpenFile(path, false); }).find(JournalPathOf(path) + ") cannot be rolled back"),
            std::string::npos);
  EXPECT_EQ(testing::ReadFileBytes(path), before);
}

}  // namespace
}  // namespace superncn::h5
