// Result files appear whole or not at all: written to a temporary name beside the target, flushed
// to disk, then renamed over it (rename is atomic within a file system). Only regular files are
// ever replaced: a target that is a folder, a FIFO, a device or a socket (or a symbolic link to
// one) is an error naming the path, so `--out /dev/null` never replaces /dev/null.
//
// Also here: the checks that commands run before any work (CheckOutputDir, CheckOutputFile), the
// bounded reader of input files (ReadInputFile), the checksum recorded for result files
// (Fnv1a64Hex) and the advisory lock of a sweep folder (FileLock).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace tunebench {

// An output path that cannot be written (not a regular file, not a folder, not writable, locked
// by another process). Bad input: the program exits 2 (it derives from std::invalid_argument).
class OutputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A file read back (a cache, a manifest, a shard) that cannot be trusted: not a regular file (a
// FIFO, a device, a folder, a symbolic link), larger than its limit, or holding values that do
// not verify. what() names the file and the problem. The program exits 3 (kExitDamagedRuns).
class DamagedFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Calls write(stream) into a temporary file `<path>.tmp.<host>.<pid>.<n>` (created exclusively),
// fsyncs it and renames it to `path`, creating parent folders. The file is created with openat
// in its opened folder with O_NOFOLLOW: a symbolic link at `path` is refused (OutputError naming
// it), whatever it points to, so a link planted in an output folder never carries a write
// outside it. Temporaries of this host's processes that are no longer alive (an interrupted
// earlier write) beside `path` are removed first.
// Throws OutputError when `path` exists and is not a regular file, or a parent is not a folder;
// std::runtime_error (naming the path) on any other failure. The temporary is always removed
// (also on SIGTERM, SIGINT and SIGHUP once InstallSignalCleanup has run).
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

// The same for `root / relative`, where `root` is the folder the user named (created when
// missing; a link there is followed, the user chose it): every folder of `relative` below it is
// opened (or created) with O_NOFOLLOW, relative to the folder above, so a symbolic link planted
// at any component below `root` (`runs/<id>` → /etc) is refused with an OutputError naming it.
// `relative` must not be absolute nor contain "..".
void WriteFileBelow(const std::filesystem::path& root, const std::filesystem::path& relative,
                    const std::function<void(std::ostream&)>& write);
void WriteFileBelow(const std::filesystem::path& root, const std::filesystem::path& relative,
                    const std::string& content);

// Throws OutputError naming the first component of `relative` below `root` that is a symbolic
// link (missing components are fine: they will be created as folders).
void CheckNoLinksBelow(const std::filesystem::path& root, const std::filesystem::path& relative);

// Installs handlers of SIGTERM, SIGINT and SIGHUP that remove the temporaries of the atomic
// writes in flight and then end the process by the same signal (exit status 128 + n), so an
// interrupted command leaves only whole files behind: a sweep or compare run again resumes.
// Signals ignored at start (nohup) stay ignored. Called once by main().
void InstallSignalCleanup();

// Reads back a file this program wrote (`what` names it in messages: "ground-truth cache"):
// opened with O_NONBLOCK | O_NOFOLLOW and checked with fstat before any read, so a FIFO, a
// device, a folder or a symbolic link in its place is refused at once (never blocks), and a
// file of more than max_bytes is refused before it is read. Throws DamagedFileError
// ("<what> '<path>' is a FIFO (named pipe), not a regular file: ...").
std::string ReadRegularFile(const std::filesystem::path& path, std::size_t max_bytes,
                            const std::string& what);

// Call at the start of a command, before any work: throws OutputError naming the path and the
// reason unless `dir` is a writable folder, or can be created as one (its nearest existing
// ancestor is a writable folder), and each of `files` (names inside `dir`) is absent or a regular
// file (a symbolic link is refused, naming it). Writability is probed by creating and removing a temporary folder; nothing is left.
void CheckOutputDir(const std::string& dir, const std::vector<std::string>& files = {});

// The same for one output file (`simulate --out trace.csv`): `file` is absent or a regular file
// (not a symbolic link), and its folder passes CheckOutputDir.
void CheckOutputFile(const std::string& file);

// Reads a whole input file that must be a regular file (or a link to one) of at most max_bytes.
// Returns false with *error naming the path and the reason (missing, a folder, a device such as
// /dev/zero, too large, unreadable).
bool ReadInputFile(const std::string& path, std::size_t max_bytes, std::string* content,
                   std::string* error);

// 64-bit FNV-1a of `data` as 16 hex digits: the checksum of each data file in a run manifest.
std::string Fnv1a64Hex(std::string_view data);
// The same of a file's bytes; false when it cannot be read (a folder, missing, ...).
bool Fnv1a64HexOfFile(const std::filesystem::path& path, std::string* hex, std::uintmax_t* bytes,
                      std::string* error);

// An exclusive advisory lock (flock) on `lock_file` (created with its folder if needed), held
// until destruction; the holder's pid, host and start time are written into it. When another
// process holds it: wait = false throws OutputError("<what> is locked by pid P on host H since
// T ..."), wait = true blocks until it is released. Locks are released by the kernel when the
// holder dies, so a killed sweep never leaves a stale lock.
class FileLock {
 public:
  FileLock(const std::filesystem::path& lock_file, bool wait, const std::string& what);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace tunebench
