#include "experiments/io/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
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

std::string HostName() {
  char host[256] = {0};
  if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') return "localhost";
  std::string h = host;
  std::replace(h.begin(), h.end(), '/', '_');
  return h;
}

// What an output target resolves to: the path to rename over (a link's regular target, or the
// path itself); throws OutputError when it exists and is not a regular file.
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
  if (S_ISLNK(st.st_mode)) {
    struct stat target {};
    if (::stat(path.c_str(), &target) != 0) {
      throw OutputError(fmt::format(
          "cannot write '{}': it is a symbolic link to nothing ({}); remove it or choose another path",
          path.string(), ErrnoText(errno)));
    }
    if (!S_ISREG(target.st_mode)) {
      throw OutputError(fmt::format(
          "cannot write '{}': it is a symbolic link to {}, not to a regular file; refusing to "
          "replace it", path.string(), KindOf(target.st_mode)));
    }
    std::error_code ec;
    const fs::path real = fs::canonical(path, ec);
    if (ec) throw OutputError(fmt::format("cannot write '{}': {}", path.string(), ec.message()));
    return real;
  }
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

// Temporaries of earlier writes of `target` by processes of this host that have died.
void RemoveOrphanedTemporaries(const fs::path& target, const std::string& host) {
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = target.filename().string() + ".tmp." + host + ".";
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    // <prefix><pid>.<n>
    const std::string rest = name.substr(prefix.size());
    const auto dot = rest.find('.');
    if (dot == std::string::npos) continue;
    long pid = 0;
    const auto [end_ptr, parse_error] = std::from_chars(rest.data(), rest.data() + dot, pid);
    if (parse_error != std::errc() || end_ptr != rest.data() + dot || pid <= 0) continue;
    if (pid == ::getpid()) continue;  // ours, in flight
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    std::error_code ignored;
    if (it->is_regular_file(ignored)) fs::remove(it->path(), ignored);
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

void WriteFileAtomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  static std::atomic<unsigned> counter{0};
  static const std::string host = HostName();
  const fs::path target = ResolveOutputTarget(path);
  CreateParents(target);
  RemoveOrphanedTemporaries(target, host);
  const fs::path tmp =
      target.string() + fmt::format(".tmp.{}.{}.{}", host, ::getpid(), counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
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
    // The target may have changed since it was checked: never rename over a non-regular file.
    (void)ResolveOutputTarget(target);
    if (::rename(tmp.c_str(), target.c_str()) != 0) {
      throw std::runtime_error(fmt::format("cannot rename '{}' to '{}': {}", tmp.string(),
                                           target.string(), ErrnoText(errno)));
    }
  } catch (...) {
    if (!closed) ::close(fd);
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

void WriteFileAtomically(const fs::path& path, const std::string& content) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
  });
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
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    *error = errno == ENOENT ? std::string("missing") : ErrnoText(errno);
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
