#include "formats/h5_journal.h"

#include <H5FDpublic.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <map>
#include <mutex>
#include <tuple>
#include <utility>
#include <vector>

#include "formats/import_data.h"

namespace superncn::h5 {
namespace {

// The journal: a header (magic, the file's size when it was opened), then records (offset, length, the old bytes,
// a checksum of the three). Version 1 (2026-12-24, before the syncs) had no checksums.
constexpr char kMagic[8] = {'S', 'N', 'C', 'N', 'J', 'R', 'N', '2'};
constexpr char kMagicVersion1[8] = {'S', 'N', 'C', 'N', 'J', 'R', 'N', '1'};
constexpr size_t kHeaderSize = 16, kRecordHeaderSize = 16, kChecksumSize = 8;

// FNV-1a, 64 bits: a record a crash cut or never wrote (the journal's unsynced tail) fails it.
uint64_t Checksum(const char* data, size_t size, uint64_t hash = 14695981039346656037ull) {
  for (size_t i = 0; i < size; ++i) hash = (hash ^ static_cast<unsigned char>(data[i])) * 1099511628211ull;
  return hash;
}

// fsync of the folder holding `path`: a new file's name survives a crash.
bool SyncFolderOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  const std::string folder = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  const int fd = open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = fsync(fd) == 0;
  close(fd);
  return ok;
}

bool WriteAll(int fd, const void* data, size_t size, off_t offset) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = pwrite(fd, p, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n, size -= static_cast<size_t>(n), offset += n;
  }
  return true;
}

// Reads [offset, offset + size); bytes beyond the end of the file read as zeros. False on an I/O error.
bool ReadAll(int fd, void* data, size_t size, off_t offset) {
  char* p = static_cast<char*>(data);
  while (size > 0) {
    const ssize_t n = pread(fd, p, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) {
      std::memset(p, 0, size);
      return true;
    }
    p += n, size -= static_cast<size_t>(n), offset += n;
  }
  return true;
}

struct JournaledFile {
  H5FD_t base;  // first, as HDF5 requires of a driver's file
  int fd = -1;
  std::string path;
  dev_t device = 0;
  ino_t inode = 0;
  haddr_t eoa = 0, eof = 0;
  bool writable = false;
  haddr_t committed = 0;  // the size at open: bytes below it are journaled before they change
  int journal = -1;       // opened at the first change of a committed byte
  off_t journal_end = 0;
  std::map<haddr_t, haddr_t> journaled;  // the committed ranges [begin, end) the journal holds, disjoint
};

// The part of [begin, end) that `ranges` leaves uncovered, from its first uncovered byte to its last (covered
// bytes between them included): empty (begin >= end) when all of it is covered.
std::pair<haddr_t, haddr_t> Uncovered(const std::map<haddr_t, haddr_t>& ranges, haddr_t begin, haddr_t end) {
  // The range holding a byte, if any (merged ranges never touch, so one step clears a covered run).
  const auto holding = [&](haddr_t byte) {
    auto it = ranges.upper_bound(byte);
    return it != ranges.begin() && std::prev(it)->second > byte ? std::prev(it) : ranges.end();
  };
  if (begin >= end) return {begin, begin};
  if (auto it = holding(begin); it != ranges.end()) begin = it->second;
  if (begin >= end) return {begin, begin};
  if (auto it = holding(end - 1); it != ranges.end()) end = it->first;
  return {begin, std::max(begin, end)};
}

// Adds [begin, end) to `ranges`, merging what overlaps or touches it.
void AddRange(std::map<haddr_t, haddr_t>* ranges, haddr_t begin, haddr_t end) {
  auto it = ranges->upper_bound(begin);
  if (it != ranges->begin() && std::prev(it)->second >= begin) --it;
  while (it != ranges->end() && it->first <= end) {
    begin = std::min(begin, it->first);
    end = std::max(end, it->second);
    it = ranges->erase(it);
  }
  ranges->emplace(begin, end);
}

// Appends the committed bytes of [begin, end) to the journal (created with its header on first use), but for the
// bytes it holds already: their oldest bytes are there, and a record and its sync fewer per rewrite of a range.
bool JournalOldBytes(JournaledFile* f, haddr_t begin, haddr_t end) {
  end = std::min(end, f->committed);
  std::tie(begin, end) = Uncovered(f->journaled, begin, end);
  if (begin >= end) return true;
  if (f->journal < 0) {
    f->journal = open(JournalPathOf(f->path).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (f->journal < 0) return false;
    char header[kHeaderSize];
    std::memcpy(header, kMagic, 8);
    const uint64_t committed = f->committed;
    std::memcpy(header + 8, &committed, 8);
    if (!WriteAll(f->journal, header, kHeaderSize, 0) || !SyncFolderOf(f->path)) return false;
    f->journal_end = kHeaderSize;
  }
  const uint64_t offset = begin, length = end - begin;
  std::vector<char> record(kRecordHeaderSize + length + kChecksumSize);
  std::memcpy(record.data(), &offset, 8);
  std::memcpy(record.data() + 8, &length, 8);
  if (!ReadAll(f->fd, record.data() + kRecordHeaderSize, length, static_cast<off_t>(begin))) return false;
  const uint64_t checksum = Checksum(record.data(), kRecordHeaderSize + length);
  std::memcpy(record.data() + kRecordHeaderSize + length, &checksum, kChecksumSize);
  // Written and synced before the file changes: a kill or a crash leaves the record whole (its checksum holds) or
  // never the file changed without it.
  if (!WriteAll(f->journal, record.data(), record.size(), f->journal_end) || fsync(f->journal) != 0) return false;
  f->journal_end += static_cast<off_t>(record.size());
  AddRange(&f->journaled, begin, end);
  return true;
}

JournaledFile* Of(H5FD_t* file) { return reinterpret_cast<JournaledFile*>(file); }
const JournaledFile* Of(const H5FD_t* file) { return reinterpret_cast<const JournaledFile*>(file); }

H5FD_t* Open(const char* name, unsigned flags, hid_t, haddr_t) {
  int mode = (flags & H5F_ACC_RDWR) ? O_RDWR : O_RDONLY;
  if (flags & H5F_ACC_CREAT) mode |= O_CREAT;
  if (flags & H5F_ACC_TRUNC) mode |= O_TRUNC;
  if (flags & H5F_ACC_EXCL) mode |= O_EXCL;
  const int fd = open(name, mode | O_CLOEXEC, 0644);
  if (fd < 0) return nullptr;
  struct stat st;
  if (fstat(fd, &st) != 0) {
    close(fd);
    return nullptr;
  }
  auto* f = new JournaledFile();
  f->fd = fd;
  f->writable = (flags & H5F_ACC_RDWR) != 0;
  f->path = name;
  f->device = st.st_dev;
  f->inode = st.st_ino;
  f->eof = f->committed = static_cast<haddr_t>(st.st_size);
  return &f->base;
}

// Closing commits: every write of the file is done and synced, so the journal goes. (A crash that loses the
// unlink leaves the journal, which rolls this close back: the file as at the close before, whole.)
herr_t Close(H5FD_t* file) {
  JournaledFile* f = Of(file);
  bool ok = !f->writable || fsync(f->fd) == 0;
  if (f->journal >= 0) {
    ok = close(f->journal) == 0 && ok && unlink(JournalPathOf(f->path).c_str()) == 0;
  }
  ok = close(f->fd) == 0 && ok;
  delete f;
  return ok ? 0 : -1;
}

int Compare(const H5FD_t* a, const H5FD_t* b) {
  const JournaledFile *fa = Of(a), *fb = Of(b);
  if (fa->device != fb->device) return fa->device < fb->device ? -1 : 1;
  if (fa->inode != fb->inode) return fa->inode < fb->inode ? -1 : 1;
  return 0;
}

herr_t Query(const H5FD_t*, unsigned long* flags) {
  // As the default (sec2) driver, so the file's layout is the same.
  *flags = H5FD_FEAT_AGGREGATE_METADATA | H5FD_FEAT_ACCUMULATE_METADATA | H5FD_FEAT_DATA_SIEVE |
           H5FD_FEAT_AGGREGATE_SMALLDATA | H5FD_FEAT_DEFAULT_VFD_COMPATIBLE;
  return 0;
}

haddr_t GetEoa(const H5FD_t* file, H5FD_mem_t) { return Of(file)->eoa; }

herr_t SetEoa(H5FD_t* file, H5FD_mem_t, haddr_t addr) {
  Of(file)->eoa = addr;
  return 0;
}

haddr_t GetEof(const H5FD_t* file, H5FD_mem_t) { return Of(file)->eof; }

herr_t GetHandle(H5FD_t* file, hid_t, void** handle) {
  *handle = &Of(file)->fd;
  return 0;
}

herr_t Read(H5FD_t* file, H5FD_mem_t, hid_t, haddr_t addr, size_t size, void* buffer) {
  return ReadAll(Of(file)->fd, buffer, size, static_cast<off_t>(addr)) ? 0 : -1;
}

herr_t Write(H5FD_t* file, H5FD_mem_t, hid_t, haddr_t addr, size_t size, const void* buffer) {
  JournaledFile* f = Of(file);
  if (!JournalOldBytes(f, addr, addr + size)) return -1;
  if (!WriteAll(f->fd, buffer, size, static_cast<off_t>(addr))) return -1;
  f->eof = std::max(f->eof, addr + size);
  return 0;
}

herr_t Flush(H5FD_t*, hid_t, hbool_t) { return 0; }

herr_t Truncate(H5FD_t* file, hid_t, hbool_t) {
  JournaledFile* f = Of(file);
  if (f->eoa == f->eof) return 0;
  if (!JournalOldBytes(f, f->eoa, f->eof)) return -1;  // a shrink below the committed size
  if (ftruncate(f->fd, static_cast<off_t>(f->eoa)) != 0) return -1;
  f->eof = f->eoa;
  return 0;
}

herr_t Lock(H5FD_t* file, hbool_t rw) { return flock(Of(file)->fd, (rw ? LOCK_EX : LOCK_SH) | LOCK_NB) == 0 ? 0 : -1; }

herr_t Unlock(H5FD_t* file) { return flock(Of(file)->fd, LOCK_UN) == 0 ? 0 : -1; }

H5FD_class_t DriverClass() {
  H5FD_class_t c;
  std::memset(&c, 0, sizeof(c));
  c.name = "superncn_journaled";
  c.maxaddr = (static_cast<haddr_t>(1) << (8 * sizeof(off_t) - 1)) - 1;
  c.fc_degree = H5F_CLOSE_WEAK;
  c.open = Open;
  c.close = Close;
  c.cmp = Compare;
  c.query = Query;
  c.get_eoa = GetEoa;
  c.set_eoa = SetEoa;
  c.get_eof = GetEof;
  c.get_handle = GetHandle;
  c.read = Read;
  c.write = Write;
  c.flush = Flush;
  c.truncate = Truncate;
  c.lock = Lock;
  c.unlock = Unlock;
  const H5FD_mem_t map[H5FD_MEM_NTYPES] = H5FD_FLMAP_DICHOTOMY;
  std::memcpy(c.fl_map, map, sizeof(map));
  return c;
}

// The driver's id, registered at first use (HDF5 keeps registered drivers per process).
hid_t DriverId() {
  static const H5FD_class_t kClass = DriverClass();
  static hid_t id = -1;
  static std::once_flag once;
  std::call_once(once, [] { id = H5FDregister(&kClass); });
  if (id < 0) throw InputFileError("HDF5 refused the journaled file driver");
  return id;
}

}  // namespace

std::string JournalPathOf(const std::string& path) { return path + ".journal"; }

hid_t JournaledFileAccess() {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (fapl < 0 || H5Pset_driver(fapl, DriverId(), nullptr) < 0) {
    if (fapl >= 0) H5Pclose(fapl);
    throw InputFileError("HDF5 refused the journaled file driver");
  }
  return fapl;
}

bool RollBackInterruptedWrite(const std::string& path) {
  const std::string journal_path = JournalPathOf(path);
  struct stat st;
  if (stat(journal_path.c_str(), &st) != 0) return false;
  const auto fail = [&](const std::string& why) {
    return InputFileError(path + ": an interrupted write (" + journal_path + ") cannot be rolled back: " + why);
  };
  const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) throw fail(std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { close(fd); }
  } closer{fd};
  // A writer holds its file locked while its journal exists; the lock taken, that writer is gone.
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    throw InputFileError(path + ": being written by another process (its journal " + journal_path +
                         " exists and the file is locked)");
  }
  const int jfd = open(journal_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (jfd < 0) throw fail(std::strerror(errno));
  std::vector<char> bytes(static_cast<size_t>(st.st_size));
  const bool read = ReadAll(jfd, bytes.data(), bytes.size(), 0);
  close(jfd);
  if (!read) throw fail("the journal cannot be read");
  const bool whole_header = bytes.size() >= kHeaderSize;
  // An empty journal (cut right after its creation) has nothing to compare: memcmp may not see a null pointer.
  const size_t magic_bytes = std::min<size_t>(8, bytes.size());
  const bool version1 = !bytes.empty() && std::memcmp(bytes.data(), kMagicVersion1, magic_bytes) == 0;
  if (!bytes.empty() && !version1 && std::memcmp(bytes.data(), kMagic, magic_bytes) != 0) {
    throw fail("the journal is not one of this project's");
  }
  const size_t checksum_size = version1 ? 0 : kChecksumSize;
  // A journal short of its header was cut before the first committed byte changed: nothing to restore.
  if (whole_header) {
    uint64_t committed;
    std::memcpy(&committed, bytes.data() + 8, 8);
    struct Record {
      uint64_t offset, length;
      const char* data;
    };
    std::vector<Record> records;
    for (size_t at = kHeaderSize; at + kRecordHeaderSize <= bytes.size();) {
      Record r;
      std::memcpy(&r.offset, bytes.data() + at, 8);
      std::memcpy(&r.length, bytes.data() + at + 8, 8);
      // Cut short or not whole (a crash's unsynced tail): its bytes were never changed, nor any after it.
      const size_t remaining = bytes.size() - at - kRecordHeaderSize;
      if (remaining < checksum_size || r.length > remaining - checksum_size) break;
      r.data = bytes.data() + at + kRecordHeaderSize;
      if (!version1) {
        uint64_t checksum;
        std::memcpy(&checksum, r.data + r.length, kChecksumSize);
        if (checksum != Checksum(bytes.data() + at, kRecordHeaderSize + r.length)) break;
      }
      records.push_back(r);
      at += kRecordHeaderSize + r.length + checksum_size;
    }
    if (ftruncate(fd, static_cast<off_t>(committed)) != 0) throw fail(std::strerror(errno));
    // Newest first, so that a range journaled twice ends with its oldest (committed) bytes.
    for (auto r = records.rbegin(); r != records.rend(); ++r) {
      if (!WriteAll(fd, r->data, r->length, static_cast<off_t>(r->offset))) throw fail(std::strerror(errno));
    }
    if (fsync(fd) != 0) throw fail(std::strerror(errno));
  }
  if (unlink(journal_path.c_str()) != 0) throw fail(std::strerror(errno));
  return true;
}

}  // namespace superncn::h5
