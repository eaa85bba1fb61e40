// `tunebench gradient`: IFT's gradient estimate at ρ against central finite differences of J.
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/suite/landscape.h"
#include "tuners/ift/ift_gradient.h"
#include "tuners/ift/ift_tuner.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {
constexpr double kMinRelativeStep = 1e-12;
constexpr double kMaxRelativeStep = 0.5;
}  // namespace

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
  cmd->add_option("--kp", *kp, "kP (default: tuner.initial_gains, or controller.kp)");
  cmd->add_option("--kd", *kd, "kD (default: tuner.initial_gains, or controller.kd)");
  cmd->add_option("--injection-scale", *scale, "s of r² = −s·y¹ (default tuner.ift.injection_scale)");
  cmd->add_option("--h", *h, "relative finite-difference step")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_flag("--json", *json, "one JSON object on stdout");
  cmd->callback([=] {
    Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
    if (*kp || *kd) {
      if (config.tuner.initial_gains.empty()) {
        config.tuner.initial_gains = {config.controller.options.Table<RobustController::Options>("robust").kp, config.controller.options.Table<RobustController::Options>("robust").kd};
      }
      if (config.tuner.initial_gains.size() == 2) {
        if (*kp) config.tuner.initial_gains[0] = **kp;
        if (*kd) config.tuner.initial_gains[1] = **kd;
      }
    }
    if (*scale) config.tuner.options.Table<IftTuner::Options>("ift").injection_scale = **scale;
    Validate(config);
    const StudySetup setup = BuildSetup(config);
    std::string why;
    if (!IftTuner(config.tuner.options.Table<IftTuner::Options>("ift")).Accepts(setup.gains.box, &why)) throw ConfigError(why);
    const GainVector& rho = setup.gains.initial;
    // Central differences at ρ_i (1 ± h): the steps must be other numbers than ρ_i (h = 1e-300
    // would give [0, 0]) and stay positive (h = 1 would run at a gain of 0).
    if (!(*h >= kMinRelativeStep && *h <= kMaxRelativeStep)) {
      throw ConfigError(fmt::format(
          "--h = {} is invalid: expected a relative finite-difference step in [{}, {}] (the "
          "steps are ρ_i (1 ± h): they must differ from ρ_i in double precision and stay > 0)",
          *h, kMinRelativeStep, kMaxRelativeStep));
    }
    for (Eigen::Index i = 0; i < rho.size(); ++i) {
      const double lo = rho[i] * (1 - *h), hi = rho[i] * (1 + *h);
      if (!(lo < rho[i] && rho[i] < hi && lo > 0)) {
        throw ConfigError(fmt::format(
            "--h = {} is invalid at gain {} = {}: its steps {} and {} do not bracket it with "
            "positive gains; expected a larger --h (or a gain > 0)",
            *h, setup.gains.box.name(static_cast<int>(i)), rho[i], lo, hi));
      }
    }
    const double s = config.tuner.options.Table<IftTuner::Options>("ift").injection_scale;
    ExperimentInput in;
    in.gains = rho;
    Trace e1, e2;
    setup.clean_runner->Run(in, &e1);
    const Eigen::MatrixXd reference = -s * e1.y;
    in.reference = &reference;
    setup.clean_runner->Run(in, &e2);
    if (!e1.status.ok() || !e2.status.ok()) {
      throw std::runtime_error("an experiment did not complete: " +
                               (e1.status.ok() ? e2.status.message : e1.status.message));
    }
    const double lambda = setup.lambda.value;
    const Eigen::Vector2d ift =
        EstimateIftGradient(e1, e2, e1, rho, lambda, s, IftGradientVariant::kCorrected).gradient;
    const Eigen::Vector2d fd = FiniteDifferenceGradient(*setup.clean_runner, lambda, rho, *h);
    const double error = (ift - fd).norm() / fd.norm();
    if (*json) {
      std::cout << nlohmann::json{{"kp", rho[0]}, {"kd", rho[1]}, {"lambda", lambda},
                                  {"injection_scale", s}, {"h", *h},
                                  {"ift", {ift[0], ift[1]}}, {"fd", {fd[0], fd[1]}},
                                  {"relative_error", error}}.dump()
                << std::endl;
    } else {
      std::cout << fmt::format("ρ = [{}, {}], λ = {:.6g}, s = {}\n  IFT   [{:.6g}, {:.6g}]\n  FD    "
                               "[{:.6g}, {:.6g}]  (central, h = {})\n  relative error {:.2f} %\n",
                               rho[0], rho[1], lambda, s, ift[0], ift[1], fd[0], fd[1], *h,
                               100 * error);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
