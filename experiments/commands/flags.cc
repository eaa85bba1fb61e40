#include "experiments/commands/flags.h"

#include <charconv>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/config/config.h"  // ShortenForMessage
#include "experiments/config/suggest.h"
#include "lib/components/components.h"
#include "tuners/registry.h"

namespace tunebench {
namespace {

CLI::Validator NameIn(const std::string& what, std::vector<std::string> (*names)(),
                      const std::string& lister) {
  return CLI::Validator(
      [what, names, lister](std::string& input) -> std::string {
        const std::vector<std::string> known = names();
        for (const std::string& name : known) {
          if (input == name) return "";
        }
        const std::string nearest = NearestName(input, known);
        return fmt::format("'{}' is not a {}{}: expected one of {} ({})", ShortenForMessage(input),
                           what, nearest.empty() ? "" : fmt::format(" (did you mean '{}'?)", nearest),
                           fmt::join(known, ", "), lister);
      },
      "NAME");
}

std::vector<std::string> TunerNames() { return Tuners().names(); }
std::vector<std::string> ControllerNames() { return Controllers().names(); }

// The subcommand argv names (through nested ones: `reference build`), and where its own
// arguments begin.
const CLI::App* Addressed(const CLI::App& app, int argc, char** argv, int* first, std::string* path) {
  const CLI::App* at = &app;
  int i = 1;
  for (; i < argc; ++i) {
    const CLI::App* next = nullptr;
    for (const CLI::App* sub : at->get_subcommands([](const CLI::App*) { return true; })) {
      if (sub->get_name() == argv[i]) next = sub;
    }
    if (next == nullptr) break;
    at = next;
    *path += (path->empty() ? "" : " ") + at->get_name();
  }
  *first = i;
  return at;
}

}  // namespace

CLI::Validator IntegerIn(long lo, long hi) {
  const std::string expected = hi == std::numeric_limits<long>::max()
                                   ? fmt::format("an integer >= {}", lo)
                                   : fmt::format("an integer in [{}, {}]", lo, hi);
  return CLI::Validator(
      [lo, hi, expected](std::string& input) -> std::string {
        long value = 0;
        const auto [end, error] = std::from_chars(input.data(), input.data() + input.size(), value);
        if (input.empty() || error != std::errc() || end != input.data() + input.size() ||
            value < lo || value > hi) {
          return fmt::format("'{}' is invalid: must be {}", ShortenForMessage(input), expected);
        }
        return "";
      },
      expected);
}

CLI::Validator TunerName() { return NameIn("tuner", &TunerNames, "`tunebench tuners` lists them"); }

CLI::Validator ControllerName() {
  return NameIn("controller", &ControllerNames, "`tunebench components` lists them");
}

std::string SuggestFlag(const CLI::App& app, int argc, char** argv) {
  int first = 1;
  std::string path;
  const CLI::App* command = Addressed(app, argc, argv, &first, &path);
  if (command == &app) return "";
  std::vector<std::string> flags;
  for (const CLI::Option* option : command->get_options()) {
    for (const std::string& name : option->get_lnames()) flags.push_back("--" + name);
    for (const std::string& name : option->get_snames()) flags.push_back("-" + name);
  }
  for (int i = first; i < argc; ++i) {
    std::string token = argv[i];
    if (token == "--") break;  // what follows is not flags
    if (token.size() < 2 || token[0] != '-') continue;
    // A negative number is a value ("--kp -5"), not a flag.
    if (token[1] == '.' || (token[1] >= '0' && token[1] <= '9')) continue;
    if (const std::size_t eq = token.find('='); eq != std::string::npos) token.resize(eq);
    if (std::find(flags.begin(), flags.end(), token) != flags.end()) continue;
    return fmt::format("unknown flag '{}' for '{}'{} (tunebench {} --help lists its flags)",
                       ShortenForMessage(token), path, DidYouMean(token, flags), path);
  }
  return "";
}

}  // namespace tunebench
