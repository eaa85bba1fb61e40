// Figures are drawn by Python scripts in notebooks-data/ from the CSVs a command wrote, so users
// can rerun and restyle them; the commands call the same scripts.
//
// No shell is involved: programs are started with posix_spawn and an argument vector, so an
// output folder named `o/x'; touch INJECTED; echo '` is just a folder name.
#pragma once

#include <string>
#include <vector>

namespace tunebench {

// Runs `<python> -E -s <scripts>/<script> <folder>` with an interpreter that has matplotlib and
// pandas (/usr/bin/python3, else python3 in an absolute PATH entry). <scripts> is the installed
// data folder (<bin>/../share/tunebench/notebooks-data) or else the notebooks-data/ of the source
// tree this program was built from — never the working folder, so running tunebench inside a
// downloaded results folder never executes what it holds. The script runs in its own folder,
// with sys.path = its folder and the interpreter's (no PYTHON* variables, no user site). Returns "drawn", or why not: what is missing
// (with the command that installs it), or how the script failed (its exit status or signal),
// each with the command to rerun it (shell-quoted for copying). figure_cache, when not empty,
// is handed to the script as TUNEBENCH_FIGURE_CACHE: a folder of figures by the fingerprint of
// what they are drawn from (plotting.save_all), so a new output folder with the same inputs
// copies them instead of drawing them again.
std::string DrawFigures(const std::string& script, const std::string& folder,
                        const std::string& figure_cache = "");

// Writes <folder>/report.html — every table, figure (inline SVG), the set-up and versions of a
// compare, sweep (merged) or reproduction folder in one self-contained page — with
// notebooks-data/report.py, found and run as DrawFigures runs its scripts. The script prints
// "report: <path>"; returns "written", or why not (as DrawFigures does).
std::string WriteHtmlReport(const std::string& folder);

// How a program started by RunProgram ended.
struct ProgramStatus {
  bool started = false;   // false: it could not be started (error says why)
  int exit_code = -1;     // its exit status when it exited
  int signal = 0;         // the signal that killed it, or 0
  std::string error;
  bool ok() const { return started && signal == 0 && exit_code == 0; }
  // "exit 3", "killed by signal 9", "could not start: ..."
  std::string Describe() const;
};

// Runs argv[0] (looked up on PATH when it holds no '/') with the arguments argv[1..] exactly as
// given — never through a shell — and waits for it. quiet: its stdout and stderr go to /dev/null.
// extra_environment: NAME=value entries added to (or replacing) this process's environment.
// working_dir, when not empty, is the child's working folder.
ProgramStatus RunProgram(const std::vector<std::string>& argv, bool quiet = false,
                         const std::vector<std::string>& extra_environment = {},
                         const std::string& working_dir = "");

// The folders DrawFigures looks in for its scripts, in order (absolute paths).
std::vector<std::string> PlottingScriptFolders();
// The absolute path of `script` (a bare file name) in the first of PlottingScriptFolders() that
// holds it, or "" (also for a name with a '/').
std::string FindPlottingScript(const std::string& script);
// The interpreter DrawFigures uses ("" when none has matplotlib and pandas).
const std::string& PlottingPython();
// What DrawFigures does once it has found its script: runs `script_path` (any path) on `folder`.
std::string RunPlottingScript(const std::string& script_path, const std::string& folder,
                              const std::string& figure_cache = "");

// argv as one line a POSIX shell reads back to the same words (for messages only).
std::string ShellQuote(const std::vector<std::string>& argv);

}  // namespace tunebench
