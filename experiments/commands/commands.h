// The subcommands of the `tunebench` program. Each Register* adds one subcommand to the app and
// sets what it runs; experiments/main.cc calls them all.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace tunebench {

// Exit codes shared by every command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRunFailed = 1;   // the work ran but an experiment did not complete
inline constexpr int kExitBadInput = 2;    // bad flag, config or file: nothing was written
// merge or rerun found damaged or incomplete run folders (each listed on stderr with the file and
// what is wrong); merge wrote nothing. Sweeping the study again re-runs exactly those runs.
inline constexpr int kExitDamagedRuns = 3;

// Sets *exit_code when the subcommand runs.
void RegisterSimulateCommand(CLI::App& app, int* exit_code);
void RegisterReproduceCommand(CLI::App& app, int* exit_code);
void RegisterCompareControllersCommand(CLI::App& app, int* exit_code);
void RegisterTunersCommand(CLI::App& app, int* exit_code);
void RegisterCompareCommand(CLI::App& app, int* exit_code);
void RegisterLandscapeCommand(CLI::App& app, int* exit_code);
void RegisterProblemsCommand(CLI::App& app, int* exit_code);
void RegisterTruthCommand(CLI::App& app, int* exit_code);
void RegisterReferenceCommand(CLI::App& app, int* exit_code);
void RegisterGradientCommand(CLI::App& app, int* exit_code);
// Outside tuners (experiments/external/): evaluate, instance
void RegisterEvaluateCommand(CLI::App& app, int* exit_code);
void RegisterInstanceCommand(CLI::App& app, int* exit_code);
// report DIR: report.html of a study folder
void RegisterReportCommand(CLI::App& app, int* exit_code);
// tune, sweep, merge, rerun
void RegisterSweepCommands(CLI::App& app, int* exit_code);

// `tunebench --version`: version, git commit, build type, compiler and dependency versions.
std::string VersionText();
// When argv[1] is not a subcommand (nor an option), "unknown command 'X'; did you mean 'Y'?"
// naming the nearest one by edit distance; empty otherwise.
std::string SuggestSubcommand(const CLI::App& app, int argc, char** argv);

}  // namespace tunebench
