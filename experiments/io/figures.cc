#include "experiments/io/figures.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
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
                         const std::vector<std::string>& extra_environment,
                         const std::string& working_dir) {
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
  if (!working_dir.empty()) {
    if (int rc = ::posix_spawn_file_actions_addchdir_np(&actions, working_dir.c_str()); rc != 0) {
      ::posix_spawn_file_actions_destroy(&actions);
      status.error = fmt::format("cannot run in '{}': {}", working_dir, std::strerror(rc));
      return status;
    }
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

namespace {

namespace fs = std::filesystem;

// The folder of this program's executable (from /proc/self/exe), or empty.
fs::path ProgramFolder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// The python3 on PATH, looked up in absolute PATH entries only (an entry "" or "." would be the
// working folder), or empty.
std::string Python3OnPath() {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return "";
  std::string_view rest(path);
  for (;;) {
    const std::size_t colon = rest.find(':');
    const std::string entry(rest.substr(0, colon));
    if (!entry.empty() && entry.front() == '/') {
      const fs::path candidate = fs::path(entry) / "python3";
      if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    }
    if (colon == std::string_view::npos) break;
    rest.remove_prefix(colon + 1);
  }
  return "";
}

}  // namespace

std::vector<std::string> PlottingScriptFolders() {
  std::vector<std::string> folders;
  if (const fs::path bin = ProgramFolder(); !bin.empty()) {
    folders.push_back((bin / ".." / "share" / "tunebench" / "notebooks-data").lexically_normal().string());
  }
  std::error_code ec;
  folders.push_back(fs::absolute(fs::path(TUNEBENCH_SOURCE_DIR) / "notebooks-data", ec)
                        .lexically_normal()
                        .string());
  return folders;
}

std::string FindPlottingScript(const std::string& script) {
  if (script.empty() || script.find('/') != std::string::npos || script == "." || script == "..") {
    return "";
  }
  for (const std::string& folder : PlottingScriptFolders()) {
    const fs::path path = fs::path(folder) / script;
    std::error_code ec;
    if (fs::is_regular_file(path, ec)) return path.string();
  }
  return "";
}

const std::string& PlottingPython() {
  // Debian's python3-matplotlib lives under /usr/bin/python3, which a pyenv or venv python3 on
  // PATH may not see.
  // Probed once per process, by finding the packages without importing them (an import of
  // matplotlib and pandas takes about a second, which the script then spends again), in
  // isolated mode (-I: neither the working folder nor PYTHON* variables nor the user's
  // site-packages are looked at).
  static const std::string python = [] {
    std::vector<std::string> candidates = {"/usr/bin/python3"};
    if (const std::string on_path = Python3OnPath(); !on_path.empty()) candidates.push_back(on_path);
    for (const std::string& candidate : candidates) {
      if (RunProgram({candidate, "-I", "-c",
                      "import importlib.util, sys; sys.exit(0 if all(importlib.util.find_spec(m) "
                      "for m in ('matplotlib', 'pandas')) else 1)"},
                     /*quiet=*/true, {}, "/")
              .ok()) {
        return candidate;
      }
    }
    return std::string();
  }();
  return python;
}

namespace {

// How a script's outcome is worded: figures are "drawn" by "the plotting script", the page is
// "written" by "report.py".
struct ScriptWords {
  const char* done;     // "drawn"
  const char* not_done; // "not drawn"
  const char* who;      // "the plotting script"
};
constexpr ScriptWords kFigureWords{"drawn", "not drawn", "the plotting script"};
constexpr ScriptWords kReportWords{"written", "not written", "report.py"};

std::string RunScript(const std::string& script_path, const std::string& folder,
                      const std::string& figure_cache, const ScriptWords& words) {
  std::error_code ec;
  const fs::path script = fs::absolute(script_path, ec).lexically_normal();
  const std::string out = fs::absolute(folder, ec).lexically_normal().string();
  const std::string& python = PlottingPython();
  if (python.empty()) {
    return std::string(words.not_done) +
           ": matplotlib/pandas are missing — install them with `apt-get install "
           "python3-matplotlib python3-pandas`, then run `" +
           ShellQuote({"python3", script.string(), out}) + "`";
  }
  // -E: no PYTHON* variable (PYTHONPATH, PYTHONHOME, PYTHONSTARTUP) is read; -s: no user
  // site-packages. sys.path is the script's own folder and the interpreter's; the script runs in
  // its own folder, so nothing in the working folder (a planted plotting.py or matplotlibrc)
  // is read.
  const std::vector<std::string> command = {python, "-E", "-s", script.string(), out};
  std::vector<std::string> environment = {"PYTHONPATH=" + script.parent_path().string()};
  if (!figure_cache.empty()) {
    environment.push_back("TUNEBENCH_FIGURE_CACHE=" + fs::absolute(figure_cache, ec).lexically_normal().string());
  }
  const ProgramStatus status =
      RunProgram(command, /*quiet=*/false, environment, script.parent_path().string());
  if (status.ok()) return words.done;
  return std::string(words.not_done) + ": " + words.who + " failed (" + status.Describe() + "): rerun `" +
         ShellQuote(command) + "`";
}

// Finds `script` among the installation's scripts (never the working folder's, which may be a
// downloaded results folder) and runs it.
std::string FindAndRunScript(const std::string& script, const std::string& folder,
                             const std::string& figure_cache, const ScriptWords& words) {
  const std::string path = FindPlottingScript(script);
  if (path.empty()) {
    std::string where;
    for (const std::string& f : PlottingScriptFolders()) where += (where.empty() ? "" : " nor ") + f;
    return std::string(words.not_done) + ": " + script + " not found in " + where;
  }
  return RunScript(path, folder, figure_cache, words);
}

}  // namespace

std::string RunPlottingScript(const std::string& script_path, const std::string& folder,
                              const std::string& figure_cache) {
  return RunScript(script_path, folder, figure_cache, kFigureWords);
}

std::string DrawFigures(const std::string& script, const std::string& folder,
                        const std::string& figure_cache) {
  return FindAndRunScript(script, folder, figure_cache, kFigureWords);
}

std::string WriteHtmlReport(const std::string& folder) {
  return FindAndRunScript("report.py", folder, "", kReportWords);
}

}  // namespace tunebench
