// `tunebench gradient`: IFT's gradient estimate at ρ against central finite differences of J.
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/config/config.h"
#include "experiments/studies/landscape.h"
#include "lib/control/robust_controller.h"
#include "tuners/ift/ift_gradient.h"

namespace tunebench {

void RegisterGradientCommand(CLI::App& app, int* exit_code) {
  auto config_path = std::make_shared<std::string>();
  auto kp = std::make_shared<std::optional<double>>();
  auto kd = std::make_shared<std::optional<double>>();
  auto scale = std::make_shared<std::optional<double>>();
  auto h = std::make_shared<double>(1e-4);
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "gradient", "IFT's gradient estimate (noise-free, 2 experiments) at ρ against central "
                  "finite differences of J (4 experiments).");
  cmd->add_option("--config", *config_path, "TOML config")->check(CLI::ExistingFile);
  cmd->add_option("--kp", *kp, "kP (default tuner.initial_gains)");
  cmd->add_option("--kd", *kd, "kD (default tuner.initial_gains)");
  cmd->add_option("--injection-scale", *scale, "s of r² = −s·y¹ (default tuner.ift.injection_scale)");
  cmd->add_option("--h", *h, "relative finite-difference step")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_flag("--json", *json, "one JSON object on stdout");
  cmd->callback([=] {
    Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
    if (*kp) config.tuner.initial_gains[0] = **kp;
    if (*kd) config.tuner.initial_gains[1] = **kd;
    if (*scale) config.tuner.ift.injection_scale = **scale;
    Validate(config);
    const LambdaChoice lambda = ResolveLambda(config);
    const Scenario scenario = BuildScenario(config);
    const auto experiment = std::make_shared<const Experiment>(
        scenario, std::make_shared<RobustController>(scenario.system), BuildSimulationOptions(config));
    const GainVector rho = BuildInitialGains(config);
    const double s = config.tuner.ift.injection_scale;
    ExperimentInput in;
    in.gains = rho;
    const Trace e1 = experiment->Run(in);
    const Eigen::MatrixXd reference = -s * e1.y;
    in.reference = &reference;
    const Trace e2 = experiment->Run(in);
    if (!e1.status.ok() || !e2.status.ok()) {
      throw std::runtime_error("an experiment did not complete: " +
                               (e1.status.ok() ? e2.status.message : e1.status.message));
    }
    const Eigen::Vector2d ift =
        EstimateIftGradient(e1, e2, e1, rho, lambda.value, s, IftGradientVariant::kCorrected).gradient;
    const Eigen::Vector2d fd =
        FiniteDifferenceGradient(*MakeSimulatedRunner(experiment), lambda.value, rho, *h);
    const double error = (ift - fd).norm() / fd.norm();
    if (*json) {
      std::cout << nlohmann::json{{"kp", rho[0]}, {"kd", rho[1]}, {"lambda", lambda.value},
                                  {"injection_scale", s}, {"h", *h},
                                  {"ift", {ift[0], ift[1]}}, {"fd", {fd[0], fd[1]}},
                                  {"relative_error", error}}.dump()
                << std::endl;
    } else {
      std::cout << fmt::format("ρ = [{}, {}], λ = {:.6g}, s = {}\n  IFT   [{:.6g}, {:.6g}]\n  FD    "
                               "[{:.6g}, {:.6g}]  (central, h = {})\n  relative error {:.2f} %\n",
                               rho[0], rho[1], lambda.value, s, ift[0], ift[1], fd[0], fd[1], *h,
                               100 * error);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
