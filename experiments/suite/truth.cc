#include "experiments/suite/truth.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/landscape.h"
#include "lib/core/random.h"
#include "tuners/nlopt/nlopt_tuner.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// Bump when the procedure changes: every cached truth is then recomputed.
constexpr const char* kProcedureVersion = "truth-v1";

std::string Fnv(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return fmt::format("{:016x}", h);
}

GroundTruth MultiStart(const StudySetup& setup, int threads) {
  const GainBox& box = setup.gains.box;
  std::vector<GainVector> starts = {setup.gains.initial};
  Random rng(StreamSeed(0x72757468ULL, 0));
  const GainVector lo = box.SearchLower(true), hi = box.SearchUpper(true);
  while (static_cast<int>(starts.size()) < kTruthStarts) {
    GainVector x(box.size());
    for (int i = 0; i < box.size(); ++i) x[i] = rng.Uniform(lo[i], hi[i]);
    starts.push_back(box.FromSearch(x, true));
  }
  std::vector<TuneSummary> ends(starts.size());
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(std::max(1, threads)));
  tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t i) {
    Problem problem(setup.clean_runner, setup.lambda.value, box, kTruthStartBudget);
    NloptTuner::Options o;
    o.algorithm = "LN_BOBYQA";
    o.xtol_rel = 1e-8;
    TuneOptions t;
    t.budget = kTruthStartBudget;
    ends[i] = NloptTuner(o).Tune(problem, starts[i], t);
  });
  GroundTruth truth;
  truth.J_star = std::numeric_limits<double>::infinity();
  for (const TuneSummary& s : ends) {
    truth.experiments += s.experiments;
    if (s.best_J < truth.J_star) {
      truth.J_star = s.best_J;
      truth.rho_star = s.best_rho;
    }
  }
  truth.procedure = fmt::format("LN_BOBYQA in log gains from {} seeded starts (ρ0 and log-uniform "
                                "in the box), {} experiments each",
                                kTruthStarts, kTruthStartBudget);
  return truth;
}

GroundTruth FromJson(const nlohmann::json& j, const std::string& key) {
  GroundTruth t;
  if (!j.is_object() || j.value("key", "") != key || j.value("version", "") != kProcedureVersion) {
    throw std::runtime_error("its key or procedure version does not match");
  }
  t.key = key;
  t.J_star = j.at("J_star").get<double>();
  t.names = j.at("names").get<std::vector<std::string>>();
  const auto rho = j.at("rho_star").get<std::vector<double>>();
  if (rho.size() != t.names.size() || !std::isfinite(t.J_star)) {
    throw std::runtime_error("rho_star and names differ in size, or J_star is not finite");
  }
  t.rho_star = Eigen::Map<const Eigen::VectorXd>(rho.data(), static_cast<Eigen::Index>(rho.size()));
  t.experiments = j.at("experiments").get<int>();
  t.procedure = j.at("procedure").get<std::string>();
  t.from_cache = true;
  return t;
}

}  // namespace

std::string TruthKey(const Config& config) {
  Config c;  // defaults everywhere but what the truth depends on
  c.scenario = config.scenario;
  c.simulation = config.simulation;
  c.controller = config.controller;
  c.cost = config.cost;
  c.tuner.gains = config.tuner.gains;
  c.tuner.initial_gains = config.tuner.initial_gains;  // the first multi-start
  c.compare.grid_points = config.compare.grid_points;
  return Fnv(std::string(kProcedureVersion) + "\n" + CanonicalValues(c));
}

GroundTruth ComputeGroundTruth(const StudySetup& setup, int threads) {
  GroundTruth truth;
  if (setup.gains.size() == 2 && setup.gains.box.all_log()) {
    const int points = setup.config.compare.grid_points;
    const Landscape land = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box,
                                            points, threads);
    truth.J_star = land.best_J;
    truth.rho_star = land.best_rho;
    truth.experiments = land.experiments;
    truth.procedure = fmt::format("{0} × {0} log grid + compass polish in log gains", points);
  } else {
    truth = MultiStart(setup, threads);
  }
  truth.key = TruthKey(setup.config);
  truth.names = setup.gains.names;
  return truth;
}

GroundTruth CachedGroundTruth(const Config& config, const std::string& cache_dir, int threads,
                              bool refresh, std::string* note) {
  const std::string key = TruthKey(config);
  const fs::path file = fs::path(cache_dir) / (key + ".json");
  if (!refresh && fs::exists(file)) {
    try {
      std::ifstream in(file);
      return FromJson(nlohmann::json::parse(in), key);
    } catch (const std::exception& e) {
      if (note != nullptr) {
        *note = fmt::format("ground-truth cache '{}' could not be used ({}); recomputed",
                            file.string(), e.what());
      }
    }
  }
  Config clean = config;
  clean.noise.sigma_y = clean.noise.sigma_ydot = 0;
  const GroundTruth truth = ComputeGroundTruth(BuildSetup(clean), threads);
  nlohmann::json j = {{"key", key},
                      {"version", kProcedureVersion},
                      {"names", truth.names},
                      {"rho_star", std::vector<double>(truth.rho_star.data(), truth.rho_star.data() + truth.rho_star.size())},
                      {"J_star", truth.J_star},
                      {"experiments", truth.experiments},
                      {"procedure", truth.procedure},
                      {"computed", UtcNow()},
                      {"config", ToToml(clean)}};
  WriteFileAtomically(file, j.dump(2) + "\n");
  return truth;
}

}  // namespace tunebench
