// tunebench: the command-line program.
//
// Exit codes: 0 done; 1 a run failed (or a rerun differs); 2 bad input — a flag, a config or
// study file, an output path that cannot be written — with a message naming the key or path, the
// value and what was expected, and nothing written; 3 damaged run folders (merge, rerun) or a
// file read back that cannot be trusted (DamagedFileError: a FIFO or a link in place of a cache
// file, a file over its size limit); 128 + n when killed by signal n (temporaries removed).
#include <charconv>
#include <cmath>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include "experiments/commands/commands.h"
#include "experiments/commands/flags.h"
#include "experiments/config/config.h"
#include "experiments/io/atomic_file.h"

namespace {

// CLI11's PositiveNumber and NonNegativeNumber report a failure as "not in range 0.000000 to
// 179769313486231570814527423731704356798070567525844996598917476803157260780028538760589558632766
// 878171540458953514382464234321326889464182768467546703537516986049910576551282076245490090389328
// 944075868508455133942304583236903222276...": replace their checks, on every option of every
// subcommand, by ones that say "must be > 0" / "must be >= 0".
void MakeRangeMessagesReadable(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    MakeRangeMessagesReadable(*sub);
  }
  for (CLI::Option* option : app.get_options()) {
    for (int i = 0;; ++i) {
      CLI::Validator* validator = nullptr;
      try {
        validator = option->get_validator(i);
      } catch (const CLI::OptionNotFound&) {
        break;
      }
      // CLI11 2.1 keeps these validators' tag in their description, not their name.
      const std::string tag = validator->get_description();
      if (tag != "POSITIVE" && tag != "NONNEGATIVE") continue;
      const bool positive = tag == "POSITIVE";
      validator->operation([positive](std::string& input) -> std::string {
        double value = 0;
        const auto [end, error] = std::from_chars(input.data(), input.data() + input.size(), value);
        const bool parsed = !input.empty() && error == std::errc() && end == input.data() + input.size();
        if (!parsed || !std::isfinite(value) || (positive ? !(value > 0) : !(value >= 0))) {
          return "'" + input + "' is invalid: must be a finite number " + (positive ? "> 0" : ">= 0");
        }
        return std::string();
      });
    }
  }
}

// An empty value (`--kp ""`, `--controller ""`) is an error on every option that takes one,
// never "not given": CLI11 would otherwise leave the default in place and say nothing.
void RejectEmptyValues(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) RejectEmptyValues(*sub);
  for (CLI::Option* option : app.get_options()) {
    if (option->get_type_size_min() <= 0 || option->get_items_expected_min() <= 0) continue;  // a flag
    option->check(CLI::Validator(
        [](std::string& input) -> std::string {
          if (input.find_first_not_of(" \t\r\n") == std::string::npos) {
            return "an empty value is invalid: expected a value (leave the option out for its default)";
          }
          return std::string();
        },
        "", "NONEMPTY"));
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs its own termination lines through glog; tunebench reports every stop reason itself.
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = google::GLOG_FATAL;
  // SIGTERM / SIGINT / SIGHUP remove the temporaries of writes in flight: only whole files stay.
  tunebench::InstallSignalCleanup();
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
  tunebench::RegisterProblemsCommand(app, &exit_code);
  tunebench::RegisterTruthCommand(app, &exit_code);
  tunebench::RegisterReferenceCommand(app, &exit_code);
  tunebench::RegisterSweepCommands(app, &exit_code);
  tunebench::RegisterGradientCommand(app, &exit_code);
  tunebench::RegisterEvaluateCommand(app, &exit_code);
  tunebench::RegisterInstanceCommand(app, &exit_code);
  tunebench::RegisterReportCommand(app, &exit_code);
  app.set_version_flag("--version", tunebench::VersionText());
  MakeRangeMessagesReadable(app);
  RejectEmptyValues(app);
  try {
    if (const std::string hint = tunebench::SuggestSubcommand(app, argc, argv); !hint.empty()) {
      std::cerr << "tunebench: error: " << hint << "\n";
      return tunebench::kExitBadInput;
    }
    app.parse(argc, argv);
  } catch (const CLI::ExtrasError& e) {
    // "The following arguments were not expected: 10 --budjet" becomes the flag that was typed
    // and the nearest one the command has.
    if (const std::string hint = tunebench::SuggestFlag(app, argc, argv); !hint.empty()) {
      std::cerr << "tunebench: error: " << hint << "\n";
      return tunebench::kExitBadInput;
    }
    app.exit(e);
    return tunebench::kExitBadInput;
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : tunebench::kExitBadInput;
  } catch (const tunebench::ConfigError& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitBadInput;
  } catch (const tunebench::DamagedFileError& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitDamagedRuns;
  } catch (const std::exception& e) {
    std::cerr << "tunebench: error: " << e.what() << "\n";
    return tunebench::kExitRunFailed;
  } catch (...) {
    std::cerr << "tunebench: error: an unknown exception\n";
    return tunebench::kExitRunFailed;
  }
  return exit_code;
}
