// Checks on flag values shared by the commands, with messages a person can act on. CLI11 puts
// the flag's own name in front ("--tuner: ..."), so the error names what the user typed.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace tunebench {

// An integer in [lo, hi] ("must be an integer >= 0"), not CLI11's range with a 309-digit maximum.
CLI::Validator IntegerIn(long lo, long hi);

// A registered tuner's name ("'cmaes' is not a tuner; did you mean 'pagmo-cmaes'? ..."); on a
// list option it checks each element.
CLI::Validator TunerName();
// A registered controller's name.
CLI::Validator ControllerName();

// When a parse failed on a flag the command does not have: "unknown flag '--budjet' for
// 'compare'; did you mean '--budget'? (tunebench compare --help)"; empty when every flag is known.
std::string SuggestFlag(const CLI::App& app, int argc, char** argv);

}  // namespace tunebench
