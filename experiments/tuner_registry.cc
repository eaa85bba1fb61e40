#include "experiments/tuner_registry.h"

#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "tuners/ift/ift_tuner.h"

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

}  // namespace

TunerRegistry& TunerRegistry::Global() {
  static TunerRegistry* registry = [] {
    auto* r = new TunerRegistry;
    r->Register("ift", "iterative feedback tuning, Gauss–Newton (SPEC §6; [tuner.ift])", MakeIft);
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
