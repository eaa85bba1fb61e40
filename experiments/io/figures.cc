#include "experiments/io/figures.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <filesystem>
#include <string_view>

#include <fmt/format.h>

#ifndef TUNEBENCH_SOURCE_DIR
#define TUNEBENCH_SOURCE_DIR "."
#endif

extern char** environ;

namespace tunebench {

std::string ProgramStatus::Describe() const {
  if (!started) return "could not start: " + error;
  if (signal != 0) return fmt::format("killed by signal {} ({})", signal, ::strsignal(signal));
  return fmt::format("exit {}", exit_code);
}

ProgramStatus RunProgram(const std::vector<std::string>& argv, bool quiet,
                         const std::vector<std::string>& extra_environment) {
  ProgramStatus status;
  if (argv.empty() || argv[0].empty()) {
    status.error = "no program given";
    return status;
  }
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);

  // The environment: this process's, with extra_environment's names replaced or added.
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string_view entry(*e);
    const bool replaced = std::any_of(
        extra_environment.begin(), extra_environment.end(), [&](const std::string& x) {
          const std::size_t eq = x.find('=');
          return entry.substr(0, entry.find('=')) == std::string_view(x).substr(0, eq);
        });
    if (!replaced) env.push_back(*e);
  }
  for (const std::string& x : extra_environment) env.push_back(const_cast<char*>(x.c_str()));
  env.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  if (int rc = ::posix_spawn_file_actions_init(&actions); rc != 0) {
    status.error = std::strerror(rc);
    return status;
  }
  if (quiet) {
    ::posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    ::posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  }
  // What this process has printed comes before what the child prints (stdout is a pipe, say).
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  pid_t pid = 0;
  const int rc = argv[0].find('/') == std::string::npos
                     ? ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), env.data())
                     : ::posix_spawn(&pid, args[0], &actions, nullptr, args.data(), env.data());
  ::posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    status.error = fmt::format("{}: {}", argv[0], std::strerror(rc));
    return status;
  }
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) {
      status.error = fmt::format("waiting for {}: {}", argv[0], std::strerror(errno));
      return status;
    }
  }
  status.started = true;
  if (WIFEXITED(wstatus)) {
    status.exit_code = WEXITSTATUS(wstatus);
    // posix_spawnp reports a failed exec as exit 127 in the child.
    if (status.exit_code == 127) status.error = fmt::format("{} exited 127 (not found?)", argv[0]);
  } else if (WIFSIGNALED(wstatus)) {
    status.signal = WTERMSIG(wstatus);
  }
  return status;
}

std::string ShellQuote(const std::vector<std::string>& argv) {
  std::string line;
  for (const std::string& a : argv) {
    if (!line.empty()) line += ' ';
    const bool plain = !a.empty() && a.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnop"
                                                         "qrstuvwxyz0123456789_-./=:,+@%") ==
                                         std::string::npos;
    if (plain) {
      line += a;
      continue;
    }
    line += '\'';
    for (char c : a) {
      if (c == '\'') {
        line += "'\\''";
      } else {
        line += c;
      }
    }
    line += '\'';
  }
  return line;
}

std::string DrawFigures(const std::string& script, const std::string& folder,
                        const std::string& figure_cache) {
  namespace fs = std::filesystem;
  // The scripts beside the results (run from the repository root), else those of the source
  // tree this program was built from.
  fs::path path = fs::path("notebooks-data") / script;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) path = fs::path(TUNEBENCH_SOURCE_DIR) / "notebooks-data" / script;
  if (!fs::is_regular_file(path, ec)) return "not drawn: " + path.string() + " not found";
  // Debian's python3-matplotlib lives under /usr/bin/python3, which a pyenv or venv python3 on
  // PATH may not see.
  // Probed once per process, by finding the packages without importing them (an import of
  // matplotlib and pandas takes about a second, which the script then spends again).
  static const std::string python = [] {
    for (const char* candidate : {"/usr/bin/python3", "python3"}) {
      if (RunProgram({candidate, "-c",
                      "import importlib.util, sys; sys.exit(0 if all(importlib.util.find_spec(m) "
                      "for m in ('matplotlib', 'pandas')) else 1)"},
                     /*quiet=*/true)
              .ok()) {
        return std::string(candidate);
      }
    }
    return std::string();
  }();
  if (python.empty()) {
    return "not drawn: matplotlib/pandas are missing — install them with `apt-get install "
           "python3-matplotlib python3-pandas`, then run `" +
           ShellQuote({"python3", path.string(), folder}) + "`";
  }
  const std::vector<std::string> command = {python, path.string(), folder};
  const ProgramStatus status = RunProgram(
      command, /*quiet=*/false,
      figure_cache.empty() ? std::vector<std::string>{}
                           : std::vector<std::string>{"TUNEBENCH_FIGURE_CACHE=" + figure_cache});
  if (status.ok()) return "drawn";
  return "not drawn: the plotting script failed (" + status.Describe() + "): rerun `" +
         ShellQuote(command) + "`";
}

}  // namespace tunebench
