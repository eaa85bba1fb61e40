// What the program says about itself: --version, and the nearest subcommand to a typo.
#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/commands/commands.h"
#include "experiments/io/manifest.h"

namespace tunebench {
namespace {

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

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
  std::string best;
  std::size_t best_distance = std::string::npos;
  for (const std::string& name : names) {
    const std::size_t d = EditDistance(given, name);
    if (d < best_distance) {
      best_distance = d;
      best = name;
    }
  }
  std::string hint = fmt::format("unknown command '{}'", given);
  if (!best.empty() && best_distance <= std::max<std::size_t>(2, given.size() / 3)) {
    hint += fmt::format("; did you mean '{}'?", best);
  }
  return hint + fmt::format(" (commands: {}; see tunebench --help)", fmt::format("{}", fmt::join(names, ", ")));
}

}  // namespace tunebench
