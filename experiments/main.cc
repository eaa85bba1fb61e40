// tunebench: the command-line program.
#include <iostream>

#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include "experiments/commands/commands.h"
#include "experiments/config/config.h"

int main(int argc, char** argv) {
  // Ceres logs its own termination lines through glog; tunebench reports every stop reason itself.
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = google::GLOG_FATAL;
  CLI::App app{
      "tunebench — compare controller tuners on closed-loop experiments.\n"
      "Reproduces 'Iterative feedback tuning for optimal repetitive constraint-following control "
      "of uncertain mechanical systems using Udwadia-Kalaba theory' (see README.md)."};
  app.require_subcommand(1);
  int exit_code = tunebench::kExitOk;
  tunebench::RegisterReproduceCommand(app, &exit_code);
  tunebench::RegisterSimulateCommand(app, &exit_code);
  tunebench::RegisterCompareControllersCommand(app, &exit_code);
  tunebench::RegisterTunersCommand(app, &exit_code);
  tunebench::RegisterCompareCommand(app, &exit_code);
  tunebench::RegisterLandscapeCommand(app, &exit_code);
  tunebench::RegisterSweepCommands(app, &exit_code);
  tunebench::RegisterGradientCommand(app, &exit_code);
  app.set_version_flag("--version", tunebench::VersionText());
  try {
    if (const std::string hint = tunebench::SuggestSubcommand(app, argc, argv); !hint.empty()) {
      std::cerr << "tunebench: error: " << hint << "\n";
      return tunebench::kExitBadInput;
    }
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : tunebench::kExitBadInput;
  } catch (const tunebench::ConfigError& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitRunFailed;
  }
  return exit_code;
}
