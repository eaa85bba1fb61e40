#include "experiments/tuner_registry.h"

#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "tuners/bo/bo_tuner.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

// Each factory hands the tuner its options straight from the config (declared once, in the
// tuner's Options::VisitFields); only the algorithm or method comes from the registry name.
std::unique_ptr<Tuner> MakeIft(const Config& config) {
  return std::make_unique<IftTuner>(config.tuner.ift);
}

NloptTuner::Options NloptOptions(const Config& config, const std::string& algorithm) {
  NloptTuner::Options o = config.tuner.nlopt;
  o.algorithm = algorithm;
  return o;
}

CeresTuner::Options CeresOptions(const Config& config, CeresTuner::Method method) {
  CeresTuner::Options o = config.tuner.ceres;
  o.method = method;
  return o;
}

std::unique_ptr<Tuner> MakeSpsa(const Config& config) {
  return std::make_unique<SpsaTuner>(config.tuner.spsa);
}

std::unique_ptr<Tuner> MakeRandom(const Config& config) {
  return std::make_unique<RandomSearchTuner>(config.tuner.random);
}

PagmoTuner::Options PagmoOptions(const Config& config, PagmoTuner::Algorithm algorithm) {
  PagmoTuner::Options o = config.tuner.pagmo;
  o.algorithm = algorithm;
  return o;
}

std::unique_ptr<Tuner> MakeBo(const Config& config) {
  return std::make_unique<BoTuner>(config.tuner.bo);
}

}  // namespace

TunerRegistry& TunerRegistry::Global() {
  static TunerRegistry* registry = [] {
    auto* r = new TunerRegistry;
    r->Register("ift", "iterative feedback tuning, Gauss–Newton, gains [kp, kd] ([tuner.ift])",
                MakeIft);
    r->Register("ift-p1", "IFT with the step-size study's best schedule γ_k = 10/k (p = 1, a = 10; "
                "the rest from [tuner.ift])",
                [](const Config& c) -> std::unique_ptr<Tuner> {
                  return std::make_unique<IftTuner>(IftTuner::P1Variant(c.tuner.ift), "ift-p1");
                });
    r->Register("ift-lm", "IFT with a Levenberg–Marquardt-damped Gauss–Newton step and "
                "backtracking on the measured J (p = 0, a = 1; the rest from [tuner.ift])",
                [](const Config& c) -> std::unique_ptr<Tuner> {
                  return std::make_unique<IftTuner>(IftTuner::LmVariant(c.tuner.ift), "ift-lm");
                });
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
    const auto pagmo = [r](PagmoTuner::Algorithm algorithm, const char* description) {
      r->Register(PagmoTuner::NameOf(algorithm), description,
                  [algorithm](const Config& c) -> std::unique_ptr<Tuner> {
                    return std::make_unique<PagmoTuner>(PagmoOptions(c, algorithm));
                  });
    };
    pagmo(PagmoTuner::Algorithm::kCmaes, "pagmo2 CMA-ES with IPOP restarts, log gains ([tuner.pagmo])");
    pagmo(PagmoTuner::Algorithm::kXnes, "pagmo2 xNES (natural evolution strategy) with IPOP restarts, log gains ([tuner.pagmo])");
    pagmo(PagmoTuner::Algorithm::kSade, "pagmo2 self-adaptive differential evolution (jDE), log gains ([tuner.pagmo])");
    pagmo(PagmoTuner::Algorithm::kPso, "pagmo2 particle swarm (constriction, lbest ring), log gains ([tuner.pagmo])");
    r->Register("bo", "Bayesian optimisation: GP on log J, expected improvement, log gains ([tuner.bo])", MakeBo);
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

std::unique_ptr<Tuner> TunerRegistry::CreateFor(const std::string& name, const Config& config,
                                                const GainBox& box) const {
  auto tuner = Create(name, config);
  std::string error;
  if (!tuner->Accepts(box, &error)) {
    throw ConfigError(fmt::format("tuner '{}' cannot tune this problem: {}", name, error));
  }
  return tuner;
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
