#include "tuners/registry.h"

#include <fmt/format.h>

#include "tuners/bo/bo_tuner.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

void AddIft(TunerRegistry* r) {
  r->Add<IftTuner::Options>("ift", "iterative feedback tuning, Gauss–Newton, gains [kp, kd] ([tuner.ift])",
                            "ift", [](const IftTuner::Options& o) { return std::make_unique<IftTuner>(o); });
  r->Add<IftTuner::Options>("ift-p1", "IFT with the step-size study's best schedule γ_k = 10/k (p = 1, "
                            "a = 10; the rest from [tuner.ift])", "ift", [](const IftTuner::Options& o) {
                              return std::make_unique<IftTuner>(IftTuner::P1Variant(o), "ift-p1");
                            });
  r->Add<IftTuner::Options>("ift-lm", "IFT with a Levenberg–Marquardt-damped Gauss–Newton step and "
                            "backtracking on the measured J (p = 0, a = 1; the rest from [tuner.ift])",
                            "ift", [](const IftTuner::Options& o) {
                              return std::make_unique<IftTuner>(IftTuner::LmVariant(o), "ift-lm");
                            });
}

void AddNlopt(TunerRegistry* r) {
  for (const char* algorithm : {"LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD", "LN_SBPLX",
                                "GN_DIRECT_L", "GN_CRS2_LM"}) {
    auto with_algorithm = [algorithm](NloptTuner::Options o) {
      o.algorithm = algorithm;
      return o;
    };
    const std::string name = NloptTuner(with_algorithm({})).name();
    r->Add<NloptTuner::Options>(name, fmt::format("NLopt {} on the (log-)gain box ([tuner.nlopt])", algorithm),
                                "nlopt", [with_algorithm](const NloptTuner::Options& o) {
                                  return std::make_unique<NloptTuner>(with_algorithm(o));
                                });
  }
}

void AddCeres(TunerRegistry* r) {
  for (const auto method : {CeresTuner::Method::kLevenbergMarquardt, CeresTuner::Method::kDogleg}) {
    auto with_method = [method](CeresTuner::Options o) {
      o.method = method;
      return o;
    };
    r->Add<CeresTuner::Options>(CeresTuner(with_method({})).name(),
                                fmt::format("Ceres {} on the 2N residuals, counted numeric Jacobians "
                                            "([tuner.ceres])", ToString(method)),
                                "ceres", [with_method](const CeresTuner::Options& o) {
                                  return std::make_unique<CeresTuner>(with_method(o));
                                });
  }
}

void AddPagmo(TunerRegistry* r) {
  const std::pair<PagmoTuner::Algorithm, const char*> algorithms[] = {
      {PagmoTuner::Algorithm::kCmaes, "pagmo2 CMA-ES with IPOP restarts, log gains ([tuner.pagmo])"},
      {PagmoTuner::Algorithm::kXnes, "pagmo2 xNES (natural evolution strategy) with IPOP restarts, log gains ([tuner.pagmo])"},
      {PagmoTuner::Algorithm::kSade, "pagmo2 self-adaptive differential evolution (jDE), log gains ([tuner.pagmo])"},
      {PagmoTuner::Algorithm::kPso, "pagmo2 particle swarm (constriction, lbest ring), log gains ([tuner.pagmo])"}};
  for (const auto& [algorithm, description] : algorithms) {
    r->Add<PagmoTuner::Options>(PagmoTuner::NameOf(algorithm), description, "pagmo",
                                [algorithm](PagmoTuner::Options o) {
                                  o.algorithm = algorithm;
                                  return std::make_unique<PagmoTuner>(o);
                                });
  }
}

}  // namespace

TunerRegistry& Tuners() {
  static TunerRegistry* registry = [] {
    auto* r = new TunerRegistry("tuner");
    AddIft(r);
    AddNlopt(r);
    AddCeres(r);
    r->Add<SpsaTuner::Options>("spsa", "SPSA, 2 experiments per iteration, log gains ([tuner.spsa])",
                               "spsa", [](const SpsaTuner::Options& o) { return std::make_unique<SpsaTuner>(o); });
    r->Add<RandomSearchTuner::Options>("random", "log-uniform random search, the floor ([tuner.random])",
                                       "random", [](const RandomSearchTuner::Options& o) {
                                         return std::make_unique<RandomSearchTuner>(o);
                                       });
    AddPagmo(r);
    r->Add<BoTuner::Options>("bo", "Bayesian optimisation: GP on log J, expected improvement, log gains ([tuner.bo])",
                             "bo", [](const BoTuner::Options& o) { return std::make_unique<BoTuner>(o); });
    return r;
  }();
  return *registry;
}

}  // namespace tunebench
