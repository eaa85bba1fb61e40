// `tunebench evaluate` (an outside tuner's counted run on a suite instance, as a JSON-lines
// protocol) and `tunebench instance` (what such a tuner may know of an instance).
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/commands/commands.h"
#include "experiments/config/config.h"
#include "experiments/external/protocol.h"
#include "experiments/external/session.h"

namespace tunebench {
namespace {

void AddSessionOptions(CLI::App* cmd, SessionOptions* o) {
  cmd->add_option("--problem", o->problem, "suite problem (`tunebench problems`)")->required();
  cmd->add_option("--instance", o->instance, "instance, >= 1")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--repetition", o->repetition, "which of the study's starts (0, 1, …)")
      ->capture_default_str()->check(CLI::Range(0, kMaxCompareRepetitions - 1));
  cmd->add_option("--budget", o->budget, "experiments of the run (default: the default suite's, 50 × gains)")
      ->check(CLI::Range(1, kMaxCompareBudget));
  cmd->add_option("--compare-seed", o->compare_seed, "compare.seed of the study the run is graded in")
      ->capture_default_str();
}

std::string Vector(const GainVector& v) {
  std::vector<std::string> items;
  for (Eigen::Index i = 0; i < v.size(); ++i) items.push_back(fmt::format("{}", v[i]));
  return fmt::format("[{}]", fmt::join(items, ", "));
}

}  // namespace

void RegisterEvaluateCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<SessionOptions>();
  auto out = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "An outside tuner's run on a suite instance: JSON-lines requests on stdin (evaluate, batch, "
                  "recommend, info, finish), one answer per line on stdout; --out writes the run record that "
                  "`compare --external` grades (docs/external.md).");
  AddSessionOptions(cmd, options.get());
  cmd->add_option("--tuner", options->tuner, "the name the run is graded under")->capture_default_str();
  cmd->add_option("--threads", options->threads, "workers of a batch (0: all cores)")->check(CLI::Range(0, 1024));
  cmd->add_option("--out", *out, "folder of run records (the record goes to OUT/<tuner>/)");
  cmd->callback([=] {
    EvaluationSession session(*options);
    ProtocolOptions protocol;
    protocol.out_dir = *out;
    *exit_code = ServeEvaluateProtocol(session, std::cin, std::cout, protocol);
  });
}

void RegisterInstanceCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<SessionOptions>();
  auto json = std::make_shared<bool>(false);
  auto repetitions = std::make_shared<int>(2);
  CLI::App* cmd = app.add_subcommand(
      "instance", "The effective set-up of a suite instance as an outside tuner meets it: its configuration "
                  "(shifted box, start box, λ, σ) as TOML, and each repetition's ρ0 and seed; --json for programs.");
  AddSessionOptions(cmd, options.get());
  cmd->add_option("--repetitions", *repetitions, "how many repetitions' starts to list")
      ->capture_default_str()->check(CLI::Range(1, kMaxCompareRepetitions));
  cmd->add_flag("--json", *json, "one JSON object: the instance's info per repetition and its configuration");
  cmd->callback([=] {
    std::vector<SessionInfo> infos;
    for (int r = 0; r < *repetitions; ++r) {
      SessionOptions o = *options;
      o.repetition = r;
      infos.push_back(EvaluationSession(o).info());
    }
    const Config config = SessionInstance(*options).setup->config;
    if (*json) {
      nlohmann::json reps = nlohmann::json::array();
      for (const SessionInfo& info : infos) reps.push_back(SessionInfoJson(info));
      std::cout << nlohmann::json{{"repetitions", reps}, {"config_toml", ToToml(config)}}.dump(2) << "\n";
    } else {
      const SessionInfo& info = infos.front();
      std::cout << fmt::format("# {} instance {}: {} gains [{}], budget {} experiments, λ = {}, noise σ = {}\n",
                               info.problem, info.instance, info.dimension, fmt::join(info.names, ", "), info.budget,
                               info.lambda, info.noise_sigma);
      std::cout << fmt::format("# box: lower {} upper {}; starts drawn in lower {} upper {}\n", Vector(info.box.lower),
                               Vector(info.box.upper), Vector(info.start.lower), Vector(info.start.upper));
      for (const SessionInfo& r : infos) {
        std::cout << fmt::format("# repetition {}: rho0 = {}, tuner seed = {}\n", r.repetition, Vector(r.rho0), r.seed);
      }
      std::cout << fmt::format("# instance key {}, reference {}\n", info.instance_key, info.reference_version);
      std::cout << ToToml(config);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
