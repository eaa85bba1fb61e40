// `tunebench tuners`: the registered tuners, for choosing tuner.kind.
#include <iostream>

#include <fmt/format.h>

#include "experiments/commands/commands.h"
#include "experiments/tuner_registry.h"

namespace tunebench {

void RegisterTunersCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("tuners", "List the tuners a config's tuner.kind may name.");
  cmd->callback([exit_code] {
    const TunerRegistry& registry = TunerRegistry::Global();
    for (const std::string& name : registry.names()) {
      std::cout << fmt::format("{:20s} {}\n", name, registry.description(name));
    }
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
