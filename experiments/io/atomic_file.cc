#include "experiments/io/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <dirent.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <functional>
#include <streambuf>
#include <system_error>

#include <fmt/format.h>

#include "experiments/io/manifest.h"
#include "lib/core/random.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

std::string ErrnoText(int error) { return std::strerror(error); }

const char* KindOf(mode_t mode) {
  if (S_ISREG(mode)) return "a regular file";
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

// "cannot write 'X': 'L' is a symbolic link (to 'T'); ..." — `link` is the component of `path`
// that is one (path itself, or a folder on its way).
std::string LinkRefusal(const fs::path& path, const fs::path& link) {
  char target[1024] = {0};
  const ssize_t n = ::readlink(link.c_str(), target, sizeof target - 1);
  std::string to = n > 0 ? std::string(target, static_cast<std::size_t>(n)) : std::string("?");
  if (to.size() > 200) to = to.substr(0, 200) + "...";
  if (link == path) {
    return fmt::format("cannot write '{}': it is a symbolic link (to '{}'); refusing to write "
                       "through a link in an output folder: remove it or choose another path",
                       path.string(), to);
  }
  return fmt::format("cannot write '{}': '{}' is a symbolic link (to '{}'); refusing to follow a "
                     "link below the output folder: remove it or choose another folder",
                     path.string(), link.string(), to);
}

std::string HostName() {
  char host[256] = {0};
  if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') return "localhost";
  std::string h = host;
  std::replace(h.begin(), h.end(), '/', '_');
  return h;
}

// Checks an output target: absent or a regular file. A symbolic link is refused whatever it
// points to (a link planted in an output folder would carry the write outside it); anything
// else that is not a regular file is refused too. Returns the path.
fs::path ResolveOutputTarget(const fs::path& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return path;
    if (errno == ENOTDIR) {
      throw OutputError(fmt::format("cannot write '{}': a folder on its path is a file",
                                    path.string()));
    }
    throw OutputError(fmt::format("cannot write '{}': {}", path.string(), ErrnoText(errno)));
  }
  if (S_ISREG(st.st_mode)) return path;
  if (S_ISLNK(st.st_mode)) throw OutputError(LinkRefusal(path, path));
  throw OutputError(fmt::format("cannot write '{}': it is {}, not a regular file; refusing to "
                                "replace it", path.string(), KindOf(st.st_mode)));
}

void CreateParents(const fs::path& target) {
  if (!target.has_parent_path()) return;
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) {
    throw OutputError(fmt::format("cannot create the folder '{}' for '{}': {}",
                                  target.parent_path().string(), target.string(), ec.message()));
  }
}

// A stream buffer over a file descriptor that remembers whether any write failed.
class FdStreamBuf final : public std::streambuf {
 public:
  explicit FdStreamBuf(int fd) : fd_(fd) { setp(buffer_, buffer_ + sizeof buffer_); }
  bool failed() const { return failed_; }
  int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  bool Drain() {
    const char* p = pbase();
    std::size_t left = static_cast<std::size_t>(pptr() - pbase());
    while (left > 0 && !failed_) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        failed_ = true;
        error_ = errno;
        break;
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    setp(buffer_, buffer_ + sizeof buffer_);
    return !failed_;
  }
  int fd_;
  bool failed_ = false;
  int error_ = 0;
  char buffer_[1 << 16];
};

void ProbeWritable(const fs::path& dir, const std::string& what) {
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    throw OutputError(fmt::format("cannot write to {}: the folder '{}' is not writable ({})", what,
                                  dir.string(), ErrnoText(errno)));
  }
  std::string probe = (dir / ".tunebench-write-test-XXXXXX").string();
  if (::mkdtemp(probe.data()) == nullptr) {
    throw OutputError(fmt::format("cannot write to {}: cannot create anything in '{}' ({})", what,
                                  dir.string(), ErrnoText(errno)));
  }
  ::rmdir(probe.c_str());
}

void CheckTargetIsRegularOrAbsent(const fs::path& path) { (void)ResolveOutputTarget(path); }

}  // namespace

namespace {

// Temporaries in flight, for the signal handler (InstallSignalCleanup): fixed slots, so that the
// handler only reads plain memory and calls unlink (async-signal-safe).
constexpr int kTempSlots = 256;
constexpr std::size_t kTempPathMax = 4096;
struct TempSlot {
  std::atomic<int> state{0};  // 0 free, 1 being filled, 2 holds a path
  char path[kTempPathMax];
};
TempSlot g_temp_slots[kTempSlots];

// Registers `path` (absolute) while it exists; unregisters on destruction.
class TempRegistration {
 public:
  explicit TempRegistration(const fs::path& path) {
    const std::string text = path.string();
    if (text.size() >= kTempPathMax) return;
    for (int i = 0; i < kTempSlots; ++i) {
      int expected = 0;
      if (g_temp_slots[i].state.compare_exchange_strong(expected, 1)) {
        std::memcpy(g_temp_slots[i].path, text.c_str(), text.size() + 1);
        g_temp_slots[i].state.store(2);
        slot_ = i;
        return;
      }
    }
  }
  ~TempRegistration() {
    if (slot_ >= 0) g_temp_slots[slot_].state.store(0);
  }
  TempRegistration(const TempRegistration&) = delete;
  TempRegistration& operator=(const TempRegistration&) = delete;

 private:
  int slot_ = -1;
};

extern "C" void RemoveTemporariesAndDie(int sig) {
  for (TempSlot& slot : g_temp_slots) {
    if (slot.state.load() == 2) ::unlink(slot.path);
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);  // delivered when the handler returns: the process ends as the signal says
}

// An open folder descriptor, closed on destruction.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  Fd& operator=(Fd&& o) noexcept {
    if (this != &o) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = o.fd_;
      o.fd_ = -1;
    }
    return *this;
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

// The relative path's components; throws OutputError on an absolute path or "..".
std::vector<std::string> ComponentsBelow(const fs::path& root, const fs::path& relative) {
  if (relative.is_absolute() || relative.empty()) {
    throw OutputError(fmt::format("cannot write '{}' below '{}': expected a relative path",
                                  relative.string(), root.string()));
  }
  std::vector<std::string> parts;
  for (const fs::path& part : relative) {
    const std::string p = part.string();
    if (p.empty() || p == ".") continue;
    if (p == "..") {
      throw OutputError(fmt::format("cannot write '{}': '..' would leave the output folder '{}'",
                                    (root / relative).string(), root.string()));
    }
    parts.push_back(p);
  }
  if (parts.empty()) {
    throw OutputError(fmt::format("cannot write '{}': expected a file name", (root / relative).string()));
  }
  return parts;
}

// Opens `root` (created with its parents when missing; a link there is the user's choice and is
// followed), then each of `folders` below it, created when missing and opened with O_NOFOLLOW: a
// symbolic link (or anything that is not a folder) at any of them is refused, naming it.
Fd OpenFolderChain(const fs::path& root, const std::vector<std::string>& folders,
                   const fs::path& whole) {
  std::error_code ec;
  if (!root.empty()) fs::create_directories(root, ec);
  if (ec) {
    throw OutputError(fmt::format("cannot create the folder '{}' for '{}': {}", root.string(),
                                  whole.string(), ec.message()));
  }
  const fs::path open_root = root.empty() ? fs::path(".") : root;
  Fd dir(::open(open_root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() < 0) {
    const int error = errno;
    if (error == ENOTDIR) {
      throw OutputError(fmt::format("cannot write '{}': '{}' is not a folder", whole.string(),
                                    open_root.string()));
    }
    throw OutputError(fmt::format("cannot write '{}': cannot open the folder '{}': {}",
                                  whole.string(), open_root.string(), ErrnoText(error)));
  }
  fs::path at = root;
  for (const std::string& name : folders) {
    at /= name;
    if (::mkdirat(dir.get(), name.c_str(), 0777) != 0 && errno != EEXIST) {
      throw OutputError(fmt::format("cannot create the folder '{}' for '{}': {}", at.string(),
                                    whole.string(), ErrnoText(errno)));
    }
    Fd next(::openat(dir.get(), name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
    if (next.get() < 0) {
      const int error = errno;
      struct stat st {};
      if (::fstatat(dir.get(), name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0) {
        if (S_ISLNK(st.st_mode)) throw OutputError(LinkRefusal(whole, at));
        if (!S_ISDIR(st.st_mode)) {
          throw OutputError(fmt::format("cannot write '{}': '{}' is {}, not a folder",
                                        whole.string(), at.string(), KindOf(st.st_mode)));
        }
      }
      throw OutputError(fmt::format("cannot write '{}': cannot open the folder '{}': {}",
                                    whole.string(), at.string(), ErrnoText(error)));
    }
    dir = std::move(next);
  }
  return dir;
}

// The final component in the open folder: absent or a regular file (never a link).
void CheckTargetAt(int dir, const std::string& name, const fs::path& whole) {
  struct stat st {};
  if (::fstatat(dir, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT) return;
    throw OutputError(fmt::format("cannot write '{}': {}", whole.string(), ErrnoText(errno)));
  }
  if (S_ISREG(st.st_mode)) return;
  if (S_ISLNK(st.st_mode)) throw OutputError(LinkRefusal(whole, whole));
  throw OutputError(fmt::format("cannot write '{}': it is {}, not a regular file; refusing to "
                                "replace it", whole.string(), KindOf(st.st_mode)));
}

// Temporaries of earlier writes of `name` (in the open folder) by processes of this host that
// have died.
void RemoveOrphanedTemporariesAt(int dir, const std::string& name, const std::string& host) {
  const std::string prefix = name + ".tmp." + host + ".";
  const int listing = ::dup(dir);
  if (listing < 0) return;
  DIR* d = ::fdopendir(listing);
  if (d == nullptr) {
    ::close(listing);
    return;
  }
  std::vector<std::string> orphans;
  while (const dirent* e = ::readdir(d)) {
    const std::string entry = e->d_name;
    if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = entry.substr(prefix.size());  // <pid>.<n>
    const auto dot = rest.find('.');
    if (dot == std::string::npos) continue;
    long pid = 0;
    const auto [end_ptr, parse_error] = std::from_chars(rest.data(), rest.data() + dot, pid);
    if (parse_error != std::errc() || end_ptr != rest.data() + dot || pid <= 0) continue;
    if (pid == ::getpid()) continue;  // ours, in flight
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    orphans.push_back(entry);
  }
  ::closedir(d);
  for (const std::string& entry : orphans) {
    struct stat st {};
    if (::fstatat(dir, entry.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISREG(st.st_mode)) {
      ::unlinkat(dir, entry.c_str(), 0);
    }
  }
}

void WriteInFolder(int dir, const std::string& name, const fs::path& whole,
                   const std::function<void(std::ostream&)>& write) {
  static std::atomic<unsigned> counter{0};
  static const std::string host = HostName();
  CheckTargetAt(dir, name, whole);
  RemoveOrphanedTemporariesAt(dir, name, host);
  const std::string tmp_name = name + fmt::format(".tmp.{}.{}.{}", host, ::getpid(), counter++);
  const fs::path tmp = whole.parent_path() / tmp_name;  // for messages and the signal handler
  std::error_code ec;
  const TempRegistration registration(fs::absolute(tmp, ec));
  const int fd = ::openat(dir, tmp_name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd < 0) {
    throw std::runtime_error(
        fmt::format("cannot open '{}' for writing: {}", tmp.string(), ErrnoText(errno)));
  }
  bool closed = false;
  try {
    FdStreamBuf buffer(fd);
    {
      std::ostream out(&buffer);
      write(out);
      out.flush();
      if (!out || buffer.failed()) {
        throw std::runtime_error(fmt::format(
            "failed writing '{}': {}", tmp.string(),
            buffer.failed() ? ErrnoText(buffer.error()) : std::string("the stream failed")));
      }
    }
    if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
      throw std::runtime_error(fmt::format("failed writing '{}': {}", tmp.string(), ErrnoText(errno)));
    }
    closed = true;
    if (::close(fd) != 0) {
      throw std::runtime_error(fmt::format("failed writing '{}': {}", tmp.string(), ErrnoText(errno)));
    }
    // The target may have changed since it was checked: never rename over anything but a
    // regular file (rename replaces a link itself, never its target, but refuse it all the same).
    CheckTargetAt(dir, name, whole);
    if (::renameat(dir, tmp_name.c_str(), dir, name.c_str()) != 0) {
      throw std::runtime_error(fmt::format("cannot rename '{}' to '{}': {}", tmp.string(),
                                           whole.string(), ErrnoText(errno)));
    }
  } catch (...) {
    if (!closed) ::close(fd);
    ::unlinkat(dir, tmp_name.c_str(), 0);
    throw;
  }
}

}  // namespace

void WriteFileBelow(const fs::path& root, const fs::path& relative,
                    const std::function<void(std::ostream&)>& write) {
  const std::vector<std::string> parts = ComponentsBelow(root, relative);
  const fs::path whole = root / relative;
  const Fd dir = OpenFolderChain(root, {parts.begin(), parts.end() - 1}, whole);
  WriteInFolder(dir.get(), parts.back(), whole, write);
}

void WriteFileBelow(const fs::path& root, const fs::path& relative, const std::string& content) {
  WriteFileBelow(root, relative, [&](std::ostream& out) {
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
  });
}

void WriteFileAtomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  if (path.empty() || !path.has_filename()) {
    throw OutputError(fmt::format("cannot write '{}': expected a file name", path.string()));
  }
  WriteFileBelow(path.parent_path(), path.filename(), write);
}

void WriteFileAtomically(const fs::path& path, const std::string& content) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
  });
}

void CheckNoLinksBelow(const fs::path& root, const fs::path& relative) {
  fs::path at = root;
  for (const std::string& part : ComponentsBelow(root, relative)) {
    at /= part;
    struct stat st {};
    if (::lstat(at.c_str(), &st) != 0) return;  // missing: created as a folder later
    if (S_ISLNK(st.st_mode)) throw OutputError(LinkRefusal(root / relative, at));
  }
}

void InstallSignalCleanup() {
  struct sigaction action {};
  action.sa_handler = RemoveTemporariesAndDie;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) {
    struct sigaction old {};
    // A signal ignored by whoever started us (nohup) stays ignored.
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(sig, &action, nullptr);
  }
}

void CheckOutputDir(const std::string& dir, const std::vector<std::string>& files) {
  const std::string what = fmt::format("the output folder '{}'", dir);
  std::error_code ec;
  fs::path wanted = fs::absolute(dir.empty() ? fs::path(".") : fs::path(dir), ec).lexically_normal();
  if (ec) throw OutputError(fmt::format("cannot write to {}: {}", what, ec.message()));
  if (wanted.filename().empty() && wanted.has_relative_path()) wanted = wanted.parent_path();  // "a/b/"
  // The nearest part of the path that exists must be a folder we may write into.
  fs::path existing = wanted;
  struct stat st {};
  while (::stat(existing.c_str(), &st) != 0) {
    if (errno != ENOENT && errno != ENOTDIR) {
      throw OutputError(fmt::format("cannot write to {}: '{}': {}", what, existing.string(),
                                    ErrnoText(errno)));
    }
    if (!existing.has_relative_path()) break;  // the root itself is missing: stat fails below
    existing = existing.parent_path();
  }
  if (!S_ISDIR(st.st_mode)) {
    throw OutputError(fmt::format("cannot write to {}: '{}' is {}, not a folder", what,
                                  existing.string(), KindOf(st.st_mode)));
  }
  ProbeWritable(existing, what);
  if (existing == wanted) {
    for (const std::string& file : files) CheckTargetIsRegularOrAbsent(wanted / file);
  }
}

void CheckOutputFile(const std::string& file) {
  if (file.empty()) throw OutputError("cannot write '': expected a file name");
  const fs::path path = file;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    throw OutputError(fmt::format("cannot write '{}': it is a folder, not a file name", file));
  }
  const fs::path resolved = ResolveOutputTarget(path);
  CheckOutputDir(resolved.has_parent_path() ? resolved.parent_path().string() : ".");
}

namespace {

constexpr int kReadStopped = -1;

// Reads fd to its end in 64 KiB chunks, handing each to chunk(data, size), which returns false to
// stop. Returns 0 at the end, kReadStopped when chunk stopped, or the errno of a failed read.
int ReadToEnd(int fd, const std::function<bool(const char*, std::size_t)>& chunk) {
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return 0;
    if (!chunk(buffer, static_cast<std::size_t>(n))) return kReadStopped;
  }
}

}  // namespace

bool ReadInputFile(const std::string& path, std::size_t max_bytes, std::string* content,
                   std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    *error = fmt::format("cannot read '{}': {}", path, ErrnoText(errno));
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    *error = fmt::format("cannot read '{}': it is {}, not a regular file", path,
                         KindOf(st.st_mode));
    ::close(fd);
    return false;
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    *error = fmt::format("cannot read '{}': it has {} bytes, more than the limit of {} bytes",
                         path, st.st_size, max_bytes);
    ::close(fd);
    return false;
  }
  content->clear();
  const int failed = ReadToEnd(fd, [&](const char* data, std::size_t n) {
    if (content->size() + n > max_bytes) return false;  // grew while read
    content->append(data, n);
    return true;
  });
  ::close(fd);
  if (failed == kReadStopped) {
    *error = fmt::format("cannot read '{}': more than the limit of {} bytes", path, max_bytes);
  } else if (failed != 0) {
    *error = fmt::format("cannot read '{}': {}", path, ErrnoText(failed));
  }
  return failed == 0;
}

std::string ReadRegularFile(const fs::path& path, std::size_t max_bytes, const std::string& what) {
  const std::string shown = path.string();
  auto fail = [&](const std::string& why) -> DamagedFileError {
    return DamagedFileError(fmt::format("{} '{}' {}", what, shown, why));
  };
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOFOLLOW);
  if (fd < 0) {
    const int error = errno;
    struct stat st {};
    if (error == ELOOP && ::lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
      throw fail("is a symbolic link: refusing to read through it (remove it)");
    }
    throw fail(fmt::format("cannot be read: {}", ErrnoText(error)));
  }
  const Fd owner(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw fail(fmt::format("cannot be read: {}", ErrnoText(errno)));
  if (!S_ISREG(st.st_mode)) {
    throw fail(fmt::format("is {}, not a regular file: refusing to read it (remove it)",
                           KindOf(st.st_mode)));
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    throw fail(fmt::format("has {} bytes, more than the limit of {} bytes for it: not read "
                           "(damaged? remove it)", st.st_size, max_bytes));
  }
  std::string content;
  content.reserve(static_cast<std::size_t>(st.st_size));
  const int failed = ReadToEnd(fd, [&](const char* data, std::size_t n) {
    if (content.size() + n > max_bytes) return false;  // grew while read
    content.append(data, n);
    return true;
  });
  if (failed == kReadStopped) throw fail(fmt::format("grew beyond the limit of {} bytes while read", max_bytes));
  if (failed != 0) throw fail(fmt::format("cannot be read: {}", ErrnoText(failed)));
  return content;
}

namespace {
std::uint64_t Fnv1a64(std::uint64_t h, const char* data, std::size_t size) {
  return tunebench::Fnv1a64(std::string_view(data, size), h);
}
}  // namespace

std::string Fnv1a64Hex(std::string_view data) {
  return fmt::format("{:016x}", Fnv1a64(kFnvOffset, data.data(), data.size()));
}

bool Fnv1a64HexOfFile(const fs::path& path, std::string* hex, std::uintmax_t* bytes,
                      std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOFOLLOW);
  if (fd < 0) {
    *error = errno == ENOENT  ? std::string("missing")
             : errno == ELOOP ? std::string("a symbolic link, not a regular file")
                              : ErrnoText(errno);
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    *error = fmt::format("{}, not a regular file", KindOf(st.st_mode));
    ::close(fd);
    return false;
  }
  std::uint64_t h = kFnvOffset;
  std::uintmax_t total = 0;
  const int failed = ReadToEnd(fd, [&](const char* data, std::size_t n) {
    h = Fnv1a64(h, data, n);
    total += n;
    return true;
  });
  ::close(fd);
  if (failed != 0) {
    *error = ErrnoText(failed);
    return false;
  }
  *hex = fmt::format("{:016x}", h);
  *bytes = total;
  return true;
}

FileLock::FileLock(const fs::path& lock_file, bool wait, const std::string& what) {
  CreateParents(lock_file);
  if (lock_file.has_parent_path()) {
    struct stat st {};
    if (::lstat(lock_file.parent_path().c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
      throw OutputError(fmt::format("cannot lock {}: {}", what,
                                    LinkRefusal(lock_file, lock_file.parent_path())));
    }
  }
  fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd_ < 0) {
    throw OutputError(fmt::format("cannot lock {}: cannot open '{}': {}", what, lock_file.string(),
                                  ErrnoText(errno)));
  }
  while (::flock(fd_, LOCK_EX | (wait ? 0 : LOCK_NB)) != 0) {
    if (errno == EINTR) continue;
    const int error = errno;
    std::string holder;
    if (error == EWOULDBLOCK) {
      char buffer[512] = {0};
      const ssize_t n = ::pread(fd_, buffer, sizeof buffer - 1, 0);
      holder = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string();
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    }
    ::close(fd_);
    fd_ = -1;
    if (error == EWOULDBLOCK) {
      throw OutputError(fmt::format(
          "{} is in use by another tunebench process ({}; lock file '{}'): wait for it to "
          "finish, or pass --wait to start when it has",
          what, holder.empty() ? std::string("holder unknown") : holder, lock_file.string()));
    }
    throw OutputError(fmt::format("cannot lock {} ('{}'): {}", what, lock_file.string(),
                                  ErrnoText(error)));
  }
  const std::string me = fmt::format("pid {} on host {} since {}\n", ::getpid(), HostName(), UtcNow());
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t n = ::pwrite(fd_, me.data(), me.size(), 0);
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

}  // namespace tunebench
