#include "experiments/suite/truth.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/setup/threads.h"
#include "lib/core/random.h"
#include "tuners/batch.h"
#include "tuners/nlopt/nlopt_tuner.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// Bump when the procedure changes: every cached truth is then recomputed. (The landscape block
// of a file is an addition: a file without one still gives its truth.)
constexpr const char* kProcedureVersion = "truth-v1";

std::string Fnv(const std::string& text) {
  return fmt::format("{:016x}", Fnv1a64(text));
}

// Counts a Problem's experiments into a shared progress line.
class ProgressCounter final : public ExperimentObserver {
 public:
  ProgressCounter(const ProgressCallback& progress, int total, std::mutex* mutex, int* done)
      : progress_(progress), total_(total), mutex_(mutex), done_(done) {}
  void OnExperiment(const ExperimentRecord&) override {
    const std::lock_guard<std::mutex> lock(*mutex_);
    const int n = ++*done_;
    if (progress_ && n % 16 == 0 && n < total_) progress_(n, total_);
  }

 private:
  const ProgressCallback& progress_;
  int total_;
  std::mutex* mutex_;
  int* done_;
};

GroundTruth MultiStart(const StudySetup& setup, int threads, const ProgressCallback& progress) {
  const GainBox& box = setup.gains.box;
  std::vector<GainVector> starts = {setup.gains.initial};
  Random rng(StreamSeed(0x72757468ULL, 0));
  const GainVector lo = box.SearchLower(true), hi = box.SearchUpper(true);
  while (static_cast<int>(starts.size()) < kTruthStarts) {
    GainVector x(box.size());
    for (int i = 0; i < box.size(); ++i) x[i] = rng.Uniform(lo[i], hi[i]);
    starts.push_back(box.FromSearch(x, true));
  }
  // The optimiser reads J only: the runs record the tuning trace.
  const std::shared_ptr<const ExperimentRunner> runner = WithTuningRecording(setup.clean_runner);
  const int planned = kTruthStarts * kTruthStartBudget;
  std::mutex mutex;
  int done = 0;
  std::vector<TuneSummary> ends(starts.size());
  ParallelForEach(starts.size(), threads, [&](std::size_t i, Trace* /*scratch*/) {
    Problem problem(runner, setup.lambda.value, box, kTruthStartBudget);
    ProgressCounter counter(progress, planned, &mutex, &done);
    problem.AddObserver(&counter);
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
  if (progress) progress(done, done);  // ends the line: starts stop early, below `planned`
  truth.procedure = fmt::format("LN_BOBYQA in log gains from {} seeded starts (ρ0 and log-uniform "
                                "in the box), {} experiments each",
                                kTruthStarts, kTruthStartBudget);
  return truth;
}

std::string GridProcedure(int points) {
  return fmt::format("{0} × {0} log grid + compass polish in log gains", points);
}

GroundTruth FromJson(const nlohmann::json& j, const std::string& key) {
  GroundTruth t;
  if (!j.is_object() || !j.contains("key") || !j["key"].is_string() || !j.contains("version") ||
      !j["version"].is_string() || j["key"].get<std::string>() != key ||
      j["version"].get<std::string>() != kProcedureVersion) {
    throw std::runtime_error("its key or procedure version does not match");
  }
  t.key = key;
  t.J_star = j.at("J_star").get<double>();
  t.names = j.at("names").get<std::vector<std::string>>();
  const auto rho = j.at("rho_star").get<std::vector<double>>();
  if (rho.empty() || rho.size() != t.names.size() || !std::isfinite(t.J_star)) {
    throw std::runtime_error("rho_star is empty or differs from names in size, or J_star is not finite");
  }
  t.rho_star = Eigen::Map<const Eigen::VectorXd>(rho.data(), static_cast<Eigen::Index>(rho.size()));
  t.experiments = j.at("experiments").get<int>();
  t.procedure = j.at("procedure").get<std::string>();
  t.from_cache = true;
  return t;
}

// JSON has no infinity: a run that did not complete (J = +∞) is stored as null.
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
double NumberOf(const nlohmann::json& v) {
  if (v.is_null()) return std::numeric_limits<double>::infinity();
  if (!v.is_number()) throw std::runtime_error("a landscape value is neither a number nor null");
  return v.get<double>();
}

nlohmann::json LandscapeJson(const Landscape& land, int points, double lambda) {
  nlohmann::json g1 = nlohmann::json::array(), g2 = nlohmann::json::array(),
                 tracking = nlohmann::json::array(), effort = nlohmann::json::array();
  for (const LandscapePoint& p : land.grid) {
    g1.push_back(p.gains[0]);
    g2.push_back(p.gains[1]);
    tracking.push_back(Number(p.tracking));
    effort.push_back(Number(p.effort));
  }
  return {{"points", points},
          {"names", land.names},
          {"lambda", lambda},
          {"gain_1", g1},
          {"gain_2", g2},
          {"tracking", tracking},
          {"effort", effort},
          {"best_rho", std::vector<double>(land.best_rho.data(), land.best_rho.data() + land.best_rho.size())},
          {"best_J", land.best_J},
          {"experiments", land.experiments}};
}

// The landscape block of a cache file, checked for shape and λ (not yet rerun).
Landscape LandscapeFromJson(const nlohmann::json& file, int points, double lambda) {
  if (!file.contains("landscape")) throw std::runtime_error("it holds no landscape");
  const nlohmann::json& j = file.at("landscape");
  if (j.at("points").get<int>() != points) {
    throw std::runtime_error(fmt::format("its landscape has {} points per axis, not {}",
                                         j.at("points").get<int>(), points));
  }
  if (j.at("lambda").get<double>() != lambda) {
    throw std::runtime_error(fmt::format("its λ = {} is not the set-up's {}",
                                         j.at("lambda").get<double>(), lambda));
  }
  Landscape land;
  land.names = j.at("names").get<std::vector<std::string>>();
  const std::size_t n = static_cast<std::size_t>(points) * static_cast<std::size_t>(points);
  const nlohmann::json &g1 = j.at("gain_1"), &g2 = j.at("gain_2"), &tracking = j.at("tracking"),
                       &effort = j.at("effort");
  if (land.names.size() != 2 || g1.size() != n || g2.size() != n || tracking.size() != n ||
      effort.size() != n) {
    throw std::runtime_error(fmt::format("its landscape does not have 2 names and {} points", n));
  }
  land.grid.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    LandscapePoint& p = land.grid[i];
    p.gains = {g1[i].get<double>(), g2[i].get<double>()};
    const CostParts parts{NumberOf(tracking[i]), NumberOf(effort[i])};
    p.tracking = parts.tracking;
    p.effort = parts.effort;
    p.J = parts.Total(lambda);
  }
  const auto best = j.at("best_rho").get<std::vector<double>>();
  if (best.size() != 2) throw std::runtime_error("its best_rho is not two gains");
  land.best_rho = Eigen::Map<const Eigen::VectorXd>(best.data(), 2);
  land.best_J = j.at("best_J").get<double>();
  land.experiments = j.at("experiments").get<int>();
  if (!std::isfinite(land.best_J) || land.experiments < static_cast<int>(n)) {
    throw std::runtime_error("its best_J is not finite or it counts too few experiments");
  }
  return land;
}

// Reruns the middle grid point and the polished optimum: the cached numbers must be the bits this
// build computes.
void CheckLandscapeAgainstSimulation(const StudySetup& setup, const Landscape& land, int threads) {
  const LandscapePoint& probe = land.grid[land.grid.size() / 2];
  GainVector rho(2);
  rho << probe.gains[0], probe.gains[1];
  const std::vector<CostParts> parts =
      BatchCostParts(*setup.clean_runner, {rho, land.best_rho}, std::min(2, BatchWorkers(threads)));
  if (!(parts[0].tracking == probe.tracking && parts[0].effort == probe.effort)) {
    throw std::runtime_error(fmt::format(
        "its grid point [{}, {}] reruns to J parts [{}, {}], not the cached [{}, {}] (the "
        "simulation changed)",
        rho[0], rho[1], parts[0].tracking, parts[0].effort, probe.tracking, probe.effort));
  }
  const double J = parts[1].Total(setup.lambda.value);
  if (!(J == land.best_J)) {
    throw std::runtime_error(fmt::format(
        "its optimum [{}, {}] reruns to J = {}, not the cached {} (the simulation changed)",
        land.best_rho[0], land.best_rho[1], J, land.best_J));
  }
}

// A cached truth must be this instance's: its gain names, ρ* finite and in the box, a positive
// experiment count, and J(ρ*) rerun on this build to the cached J*'s bits (as a landscape is
// checked), so a forged J* or ρ* is never reported.
void CheckTruthAgainstSimulation(const StudySetup& setup, const GroundTruth& t) {
  if (t.names != setup.gains.names) {
    throw std::runtime_error(fmt::format("its gain names [{}] are not the instance's [{}]",
                                         ShortenForMessage(fmt::format("{}", fmt::join(t.names, ", "))),
                                         fmt::join(setup.gains.names, ", ")));
  }
  if (t.rho_star.size() != setup.gains.box.size() || !t.rho_star.allFinite() ||
      !setup.gains.box.Contains(t.rho_star)) {
    throw std::runtime_error(fmt::format(
        "its rho_star [{}] is not a point of the instance's gain box",
        ShortenForMessage(fmt::format("{}", fmt::join(t.rho_star.data(), t.rho_star.data() + t.rho_star.size(), ", ")))));
  }
  if (t.experiments < 1) {
    throw std::runtime_error(fmt::format("its experiment count {} is not positive", t.experiments));
  }
  const std::vector<CostParts> parts =
      BatchCostParts(*setup.clean_runner, {t.rho_star}, 1);
  const double J = parts[0].Total(setup.lambda.value);
  if (!(J == t.J_star)) {
    throw std::runtime_error(fmt::format(
        "its J_star = {} is not J(rho_star) = {} as this build computes it (forged, or the "
        "simulation changed)", t.J_star, J));
  }
}

// The largest cache file a `points`-per-axis landscape (or a multi-start truth) can need: four
// numbers of at most ~30 characters per grid point, and 1 MiB for the rest.
std::size_t MaxTruthFileBytes(int points) {
  const std::size_t n = static_cast<std::size_t>(std::max(points, 0));
  return (std::size_t{1} << 20) + n * n * 4 * 32;
}

// The cache file's JSON, or std::nullopt when there is none. A FIFO, a device, a folder or a link
// in its place, or a file over the size limit, is a DamagedFileError naming it (it cannot be
// replaced safely); anything else unreadable is a std::runtime_error (recomputed).
std::optional<nlohmann::json> ReadCacheFile(const fs::path& file, int points) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(file, ec))) return std::nullopt;
  const std::string text = ReadRegularFile(file, MaxTruthFileBytes(points), "ground-truth cache");
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw std::runtime_error("it is not valid JSON (truncated or damaged)");
  return j;
}

struct NoCacheFile {};

Config NoiseFree(Config config) {
  config.noise.sigma_y = config.noise.sigma_ydot = 0;
  return config;
}

void WriteTruthFile(const fs::path& file, const std::string& key, const GroundTruth& truth,
                    const Config& clean, const Landscape* landscape, int points, double lambda) {
  nlohmann::json j = {{"key", key},
                      {"version", kProcedureVersion},
                      {"names", truth.names},
                      {"rho_star", std::vector<double>(truth.rho_star.data(), truth.rho_star.data() + truth.rho_star.size())},
                      {"J_star", truth.J_star},
                      {"experiments", truth.experiments},
                      {"procedure", truth.procedure},
                      {"computed", UtcNow()},
                      {"config", ToToml(clean)}};
  if (landscape != nullptr) j["landscape"] = LandscapeJson(*landscape, points, lambda);
  WriteFileAtomically(file, j.dump(2) + "\n");
}

GroundTruth TruthOfLandscape(const StudySetup& setup, const Landscape& land, int points) {
  GroundTruth truth;
  truth.J_star = land.best_J;
  truth.rho_star = land.best_rho;
  truth.experiments = land.experiments;
  truth.procedure = GridProcedure(points);
  truth.key = TruthKey(setup.config);
  truth.names = setup.gains.names;
  return truth;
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

GroundTruth ComputeGroundTruth(const StudySetup& setup, int threads,
                               const ProgressCallback& progress, Landscape* landscape) {
  threads = CapThreads(threads);  // experiments/setup/threads.h: never more than the cores
  GroundTruth truth;
  if (setup.gains.size() == 2 && setup.gains.box.all_log()) {
    const int points = setup.config.compare.grid_points;
    Landscape land = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box,
                                      points, threads, progress);
    truth = TruthOfLandscape(setup, land, points);
    if (landscape != nullptr) *landscape = std::move(land);
    return truth;
  }
  truth = MultiStart(setup, threads, progress);
  truth.key = TruthKey(setup.config);
  truth.names = setup.gains.names;
  return truth;
}

GroundTruth CachedGroundTruth(const Config& config, const std::string& cache_dir, int threads,
                              bool refresh, std::string* note, const ProgressCallback& progress) {
  const std::string key = TruthKey(config);
  const fs::path file = fs::path(cache_dir) / (key + ".json");
  const Config clean = NoiseFree(config);
  std::optional<StudySetup> built;
  if (!refresh) {
    try {
      if (const std::optional<nlohmann::json> j = ReadCacheFile(file, config.compare.grid_points)) {
        GroundTruth t = FromJson(*j, key);
        built.emplace(BuildSetup(clean));
        CheckTruthAgainstSimulation(*built, t);
        return t;
      }
    } catch (const DamagedFileError&) {
      throw;
    } catch (const std::exception& e) {
      if (note != nullptr) {
        *note = fmt::format("ground-truth cache '{}' could not be used ({}); recomputed",
                            file.string(), ShortenForMessage(e.what(), 400));
      }
    }
  }
  if (!built) built.emplace(BuildSetup(clean));
  const StudySetup& setup = *built;
  const ProgressCallback shown =
      progress ? progress : ReportProgress(fmt::format("computing the ground truth ({})", key));
  Landscape land;
  const GroundTruth truth = ComputeGroundTruth(setup, threads, shown, &land);
  const bool grid = !land.grid.empty();
  WriteTruthFile(file, key, truth, clean, grid ? &land : nullptr, clean.compare.grid_points,
                 setup.lambda.value);
  return truth;
}

Landscape CachedLandscape(const StudySetup& setup, int points, const std::string& cache_dir,
                          int threads, bool refresh, std::string* note,
                          const ProgressCallback& progress, bool* from_cache) {
  threads = CapThreads(threads);
  Config clean = NoiseFree(setup.config);
  clean.compare.grid_points = points;
  const std::string key = TruthKey(clean);
  const fs::path file = fs::path(cache_dir) / (key + ".json");
  if (from_cache != nullptr) *from_cache = false;
  if (!refresh) {
    try {
      const std::optional<nlohmann::json> read = ReadCacheFile(file, points);
      if (!read) throw NoCacheFile();
      const nlohmann::json& j = *read;
      FromJson(j, key);  // key, version and the truth's fields
      Landscape land = LandscapeFromJson(j, points, setup.lambda.value);
      if (land.names != std::vector<std::string>{setup.gains.box.name(0), setup.gains.box.name(1)}) {
        throw std::runtime_error("its gain names are not the set-up's");
      }
      CheckLandscapeAgainstSimulation(setup, land, threads);
      if (from_cache != nullptr) *from_cache = true;
      return land;
    } catch (const DamagedFileError&) {
      throw;
    } catch (const NoCacheFile&) {
      // none yet: computed below
    } catch (const std::exception& e) {
      if (note != nullptr) {
        *note = fmt::format("landscape cache '{}' could not be used ({}); recomputed",
                            file.string(), e.what());
      }
    }
  }
  Landscape land = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box,
                                    points, threads, progress);
  GroundTruth truth = TruthOfLandscape(setup, land, points);
  truth.key = key;
  WriteTruthFile(file, key, truth, clean, &land, points, setup.lambda.value);
  return land;
}

}  // namespace tunebench
