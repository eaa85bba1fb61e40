// What the program says about itself: --version, and the nearest subcommand to a typo.
#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/commands/commands.h"
#include "experiments/config/suggest.h"
#include "experiments/io/manifest.h"

namespace tunebench {

std::string VersionText() {
  const nlohmann::json info = BuildInfo();
  std::string text = fmt::format("tunebench {}", info.value("tunebench_version", "?"));
  for (const auto& [key, value] : info.items()) {
    if (key == "tunebench_version") continue;
    text += fmt::format("\n  {}: {}", key, value.is_string() ? value.get<std::string>() : value.dump());
  }
  return text;
}

std::string SuggestSubcommand(const CLI::App& app, int argc, char** argv) {
  if (argc < 2) return "";
  const std::string given = argv[1];
  if (given.empty() || given[0] == '-') return "";
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    names.push_back(sub->get_name());
  }
  if (std::find(names.begin(), names.end(), given) != names.end()) return "";
  const std::string hint = fmt::format("unknown command '{}'{}", given, DidYouMean(given, names));
  return hint + fmt::format(" (commands: {}; see tunebench --help)", fmt::format("{}", fmt::join(names, ", ")));
}

}  // namespace tunebench
