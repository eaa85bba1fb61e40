// `tunebench tuners` and `tunebench components`: what a config's kinds may name, straight from
// the registries (so a newly registered component is listed without touching this file).
#include <iostream>

#include <fmt/format.h>

#include "experiments/commands/commands.h"
#include "experiments/setup/setup.h"
#include "lib/components/components.h"
#include "tuners/registry.h"

namespace tunebench {
namespace {

template <class R>
void PrintFamily(const R& registry, const std::string& kind_key, const std::string& section) {
  std::cout << fmt::format("{} ({} = \"…\", options in [{}.<table>])\n", registry.family(),
                           kind_key, section);
  for (const auto& entry : registry.entries()) {
    std::cout << fmt::format("  {:20s} [{}.{}]  {}\n", entry.name, section, entry.table,
                             entry.description);
  }
}

}  // namespace

void RegisterTunersCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("tuners", "List the tuners a config's tuner.kind may name.");
  cmd->callback([exit_code] {
    for (const auto& entry : Tuners().entries()) {
      std::cout << fmt::format("{:20s} {}\n", entry.name, entry.description);
    }
    *exit_code = kExitOk;
  });
  CLI::App* components = app.add_subcommand(
      "components", "List every registered component (systems, constraints, uncertainty models, "
                    "controllers, tuners) with its options table.");
  components->callback([exit_code] {
    PrintFamily(Systems(), "scenario.system", "scenario");
    PrintFamily(Constraints(), "scenario.constraint", "scenario");
    PrintFamily(Uncertainties(), "scenario.uncertainty.kind", "scenario.uncertainty");
    PrintFamily(Controllers(), "controller.kind", "controller");
    PrintFamily(Tuners(), "tuner.kind", "tuner");
    std::cout << "Every table's keys, documented: tunebench simulate --print-config\n";
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
