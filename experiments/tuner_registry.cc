#include "experiments/tuner_registry.h"

#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

std::unique_ptr<Tuner> MakeIft(const Config& config) {
  const auto& c = config.tuner.ift;
  IftTuner::Options o;
  o.step_a = c.step_a;
  o.step_p = c.step_p;
  o.gauss_newton = c.gauss_newton;
  o.regularization = c.regularization;
  o.injection_scale = c.injection_scale;
  o.gradient = c.gradient == "paper" ? IftGradientVariant::kPaper : IftGradientVariant::kCorrected;
  o.third_experiment = c.third_experiment == "always" ? IftTuner::ThirdExperiment::kAlways
                       : c.third_experiment == "never" ? IftTuner::ThirdExperiment::kNever
                                                       : IftTuner::ThirdExperiment::kAuto;
  return std::make_unique<IftTuner>(o);
}

NloptTuner::Options NloptOptions(const Config& config, const std::string& algorithm) {
  const auto& c = config.tuner.nlopt;
  NloptTuner::Options o;
  o.algorithm = algorithm;
  o.log_gains = c.log_gains;
  o.initial_step = c.initial_step;
  o.xtol_rel = c.xtol_rel;
  o.ftol_rel = c.ftol_rel;
  return o;
}

CeresTuner::Options CeresOptions(const Config& config, CeresTuner::Method method) {
  const auto& c = config.tuner.ceres;
  CeresTuner::Options o;
  o.method = method;
  o.relative_step = c.relative_step;
  o.central_differences = c.central_differences;
  o.log_gains = c.log_gains;
  o.function_tolerance = c.function_tolerance;
  o.gradient_tolerance = c.gradient_tolerance;
  o.parameter_tolerance = c.parameter_tolerance;
  return o;
}

std::unique_ptr<Tuner> MakeSpsa(const Config& config) {
  const auto& c = config.tuner.spsa;
  SpsaTuner::Options o;
  o.a = c.a;
  o.first_step = c.first_step;
  o.c = c.c;
  o.A = c.A;
  o.alpha = c.alpha;
  o.gamma = c.gamma;
  o.max_log_step = c.max_log_step;
  o.measure_J = c.measure_J;
  return std::make_unique<SpsaTuner>(o);
}

std::unique_ptr<Tuner> MakeRandom(const Config& config) {
  RandomSearchTuner::Options o;
  o.include_initial = config.tuner.random.include_initial;
  return std::make_unique<RandomSearchTuner>(o);
}

}  // namespace

TunerRegistry& TunerRegistry::Global() {
  static TunerRegistry* registry = [] {
    auto* r = new TunerRegistry;
    r->Register("ift", "iterative feedback tuning, Gauss–Newton (SPEC §6; [tuner.ift])", MakeIft);
    // The registry name is each tuner's name(), so tables and summaries line up.
    for (const char* algorithm : {"LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD", "LN_SBPLX",
                                  "GN_DIRECT_L", "GN_CRS2_LM"}) {
      const std::string name = NloptTuner(NloptOptions(Config{}, algorithm)).name();
      r->Register(name, fmt::format("NLopt {} on the (log-)gain box ([tuner.nlopt])", algorithm),
                  [algorithm](const Config& c) -> std::unique_ptr<Tuner> {
                    return std::make_unique<NloptTuner>(NloptOptions(c, algorithm));
                  });
    }
    for (const auto method : {CeresTuner::Method::kLevenbergMarquardt, CeresTuner::Method::kDogleg}) {
      const std::string name = CeresTuner(CeresOptions(Config{}, method)).name();
      r->Register(name,
                  fmt::format("Ceres {} on the 2N residuals, counted numeric Jacobians "
                              "([tuner.ceres])",
                              ToString(method)),
                  [method](const Config& c) -> std::unique_ptr<Tuner> {
                    return std::make_unique<CeresTuner>(CeresOptions(c, method));
                  });
    }
    r->Register("spsa", "SPSA, 2 experiments per iteration, log gains ([tuner.spsa])", MakeSpsa);
    r->Register("random", "log-uniform random search, the floor ([tuner.random])", MakeRandom);
    return r;
  }();
  return *registry;
}

void TunerRegistry::Register(const std::string& name, const std::string& description,
                             TunerFactory factory) {
  for (const Entry& e : entries_) {
    if (e.name == name) throw std::invalid_argument("tuner '" + name + "' is registered twice");
  }
  entries_.push_back({name, description, std::move(factory)});
}

std::unique_ptr<Tuner> TunerRegistry::Create(const std::string& name, const Config& config) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return e.factory(config);
  }
  throw ConfigError(fmt::format("config key 'tuner.kind' = \"{}\" is invalid: expected one of {}",
                                name, fmt::join(names(), ", ")));
}

std::vector<std::string> TunerRegistry::names() const {
  std::vector<std::string> out;
  for (const Entry& e : entries_) out.push_back(e.name);
  return out;
}

std::string TunerRegistry::description(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return e.description;
  }
  return "";
}

}  // namespace tunebench
