#include "experiments/suite/reference.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <numeric>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/suite/truth.h"
#include "lib/core/random.h"
#include "tuners/batch.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"

namespace tunebench {

// The shipped file, compiled in (experiments/CMakeLists.txt writes it from
// experiments/suite/reference/suite-reference.json).
extern const char* const kShippedReferenceJson;

namespace {

namespace fs = std::filesystem;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kKeyVersion = "instance-v1";
constexpr std::size_t kMaxReferenceEntries = 10000;

std::vector<double> ToVector(const GainVector& v) { return {v.data(), v.data() + v.size()}; }
GainVector ToGains(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// The design: a Latin hypercube of kDesignPoints in the start box's search coordinates, one
// fixed stream for every instance (the box, not the draw, differs between instances).
std::vector<GainVector> Design(const GainSpace& gains) {
  const GainBox& box = gains.start;
  const int n = box.size(), m = kDesignPoints;
  Random rng(StreamSeed(Fnv1a64("J_ref design"), 0));
  std::vector<std::vector<int>> strata(static_cast<std::size_t>(n));
  for (auto& s : strata) {  // a seeded permutation per coordinate (Fisher–Yates)
    s.resize(static_cast<std::size_t>(m));
    std::iota(s.begin(), s.end(), 0);
    for (int i = m - 1; i > 0; --i) {
      const int j = static_cast<int>(rng.Uniform() * (i + 1)) % (i + 1);
      std::swap(s[static_cast<std::size_t>(i)], s[static_cast<std::size_t>(j)]);
    }
  }
  const GainVector lo = box.SearchLower(true), hi = box.SearchUpper(true);
  std::vector<GainVector> points;
  for (int p = 0; p < m; ++p) {
    GainVector x(n);
    for (int i = 0; i < n; ++i) {
      const double u = (strata[static_cast<std::size_t>(i)][static_cast<std::size_t>(p)] + rng.Uniform()) / m;
      x[i] = lo[i] + u * (hi[i] - lo[i]);
    }
    points.push_back(gains.box.Project(box.FromSearch(x, true)));
  }
  return points;
}

TuneSummary Polish(const StudySetup& setup, const std::shared_ptr<const ExperimentRunner>& runner,
                   const GainVector& from, int budget) {
  Problem problem(runner, setup.lambda.value, setup.gains.box, budget);
  NloptTuner::Options o;
  o.algorithm = "LN_BOBYQA";
  o.xtol_rel = 1e-10;
  o.initial_step = 0.01;
  TuneOptions t;
  t.budget = budget;
  return NloptTuner(o).Tune(problem, from, t);
}

ReferenceMethod Method(const std::string& name, const TuneSummary& s) {
  return {name, s.best_J, s.best_rho, s.experiments};
}

bool SameBasin(const GainVector& a, const GainVector& b) {
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!(std::abs(std::log10(a[i]) - std::log10(b[i])) <= kBasinLog10)) return false;
  }
  return true;
}

}  // namespace

void SettleReference(InstanceReference* r) {
  r->J_star = kInf;
  for (const ReferenceMethod& m : r->methods) {
    if (m.J < r->J_star) {
      r->J_star = m.J;
      r->rho_star = m.rho;
    }
  }
  if (!std::isfinite(r->J_star)) throw std::runtime_error("no method of the campaign found a finite J");
  // The precision: the spread of the polished points in ρ*'s basin — the methods that reached
  // it and the confirmation polishes from perturbed ρ* — at least kRelativeFloor · J*.
  double spread = 0;
  r->confirmed_by = 0;
  for (const ReferenceMethod& m : r->methods) {
    if (std::isfinite(m.J) && SameBasin(m.rho, r->rho_star)) {
      ++r->confirmed_by;
      spread = std::max(spread, m.J - r->J_star);
    }
  }
  r->precision = std::max(spread, kRelativeFloor * std::abs(r->J_star));
  r->J_ref = std::min(r->J_design, kReferenceCap * r->J_star);
}

ReferenceMethod PolishedMethod(const StudySetup& setup, const std::string& name, const GainVector& rho,
                               const ReferenceCampaignOptions& options) {
  ReferenceMethod m{name, setup.CleanJ(rho), rho, 1};
  if (!std::isfinite(m.J)) return m;
  const TuneSummary s = Polish(setup, WithTuningRecording(setup.clean_runner), rho,
                               options.polish_budget_per_gain * setup.gains.size());
  m.experiments += s.experiments;
  if (s.best_J < m.J) {
    m.J = s.best_J;
    m.rho = s.best_rho;
  }
  return m;
}

namespace {

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double FiniteAt(const nlohmann::json& j, const char* field) {
  if (!j.contains(field) || !j.at(field).is_number()) {
    throw std::runtime_error(fmt::format("'{}' is missing or not a number", field));
  }
  const double v = j.at(field).get<double>();
  if (!std::isfinite(v)) throw std::runtime_error(fmt::format("'{}' = {} is not finite", field, v));
  return v;
}

GainVector PositiveGains(const nlohmann::json& j, const char* field, std::size_t size) {
  const auto v = j.at(field).get<std::vector<double>>();
  if (v.size() != size) throw std::runtime_error(fmt::format("'{}' has {} values, not {}", field, v.size(), size));
  for (double x : v) {
    if (!std::isfinite(x)) throw std::runtime_error(fmt::format("'{}' holds {}", field, x));
  }
  return ToGains(v);
}

}  // namespace

std::vector<double> InstanceReference::Positions(const GainBox& box) const {
  std::vector<double> out;
  const GainVector x = box.ToSearch(rho_star, true), lo = box.SearchLower(true), hi = box.SearchUpper(true);
  for (int i = 0; i < box.size(); ++i) out.push_back((x[i] - lo[i]) / (hi[i] - lo[i]));
  return out;
}

std::string InstanceKey(const Config& config) {
  Config c;  // defaults everywhere but what the noise-free J depends on
  c.scenario = config.scenario;
  c.simulation = config.simulation;
  c.controller = config.controller;
  c.cost = config.cost;
  c.tuner.gains = config.tuner.gains;
  c.tuner.initial_gains = config.tuner.initial_gains;
  return fmt::format("{:016x}", Fnv1a64(std::string(kKeyVersion) + "\n" + CanonicalValues(c)));
}

namespace {

// The design's points and their noise-free J (+∞ for a diverged one), sorted by J (with the
// point's index): what J_ref and the point "at J_design" are read from.
struct EvaluatedDesign {
  std::vector<GainVector> points;
  std::vector<std::pair<double, std::size_t>> by_J;
};

EvaluatedDesign EvaluateDesign(const StudySetup& setup, int threads) {
  EvaluatedDesign d;
  d.points = Design(setup.gains);
  const std::vector<CostParts> parts = BatchCostParts(*setup.clean_runner, d.points, BatchWorkers(threads));
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const double v = parts[i].Total(setup.lambda.value);
    d.by_J.emplace_back(std::isfinite(v) ? v : kInf, i);
  }
  std::sort(d.by_J.begin(), d.by_J.end());
  return d;
}

}  // namespace

double ReferenceLevel(const StudySetup& setup, int threads, int* diverged) {
  const EvaluatedDesign d = EvaluateDesign(setup, threads);
  const auto& J = d.by_J;
  if (diverged != nullptr) {
    *diverged = static_cast<int>(std::count_if(J.begin(), J.end(), [](const auto& p) { return !std::isfinite(p.first); }));
  }
  // The median of an even count: the mean of the middle two (both finite, or the upper one ∞).
  const std::size_t m = J.size() / 2;
  double level = 0.5 * (J[m - 1].first + J[m].first);
  if (!std::isfinite(level)) {
    const auto last_finite = std::find_if(J.rbegin(), J.rend(), [](const auto& p) { return std::isfinite(p.first); });
    if (last_finite == J.rend()) {
      throw ConfigError("J_ref: every point of the design in the start box diverged; the problem "
                        "has no finite reference level (narrow tuner.gains.start_*)");
    }
    level = last_finite->first;
  }
  return level;
}

GainVector DesignMedianPoint(const StudySetup& setup, int threads) {
  const EvaluatedDesign d = EvaluateDesign(setup, threads);
  return d.points[d.by_J[d.by_J.size() / 2].second];
}

InstanceReference ComputeReference(const StudySetup& setup, const ReferenceCampaignOptions& options,
                                   int threads, const ProgressCallback& progress) {
  InstanceReference r;
  r.key = InstanceKey(setup.config);
  r.names = setup.gains.names;
  r.J_rho0 = setup.CleanJ(setup.gains.initial);
  r.design_points = kDesignPoints;
  r.J_design = ReferenceLevel(setup, threads, &r.design_diverged);
  r.experiments = kDesignPoints + 1;
  const int n = setup.gains.size();
  const auto runner = WithTuningRecording(setup.clean_runner);
  // 1. The ground truth's procedure (grid + compass polish in 2-D, multi-start BOBYQA).
  Config grid_config = setup.config;
  grid_config.compare.grid_points = options.grid_points;
  const StudySetup grid_setup = BuildSetup(grid_config);
  const GroundTruth truth = ComputeGroundTruth(grid_setup, threads, progress);
  r.methods.push_back({n == 2 ? "truth-grid" : "truth-multistart", truth.J_star, truth.rho_star, truth.experiments});
  // 2. DIRECT-L (global, ignores ρ0) and 3. IPOP-CMA-ES from ρ0.
  {
    NloptTuner::Options o;
    o.algorithm = "GN_DIRECT_L";
    o.xtol_rel = 0;
    const int budget = options.direct_budget_per_gain * n;
    Problem problem(runner, setup.lambda.value, setup.gains.box, budget);
    TuneOptions t;
    t.budget = budget;
    r.methods.push_back(Method("direct-l", NloptTuner(o).Tune(problem, setup.gains.initial, t)));
  }
  {
    PagmoTuner::Options o;
    o.algorithm = PagmoTuner::Algorithm::kCmaes;
    o.ftol = 1e-12;
    o.xtol = 1e-8;
    const int budget = options.cmaes_budget_per_gain * n;
    Problem problem(runner, setup.lambda.value, setup.gains.box, budget);
    TuneOptions t;
    t.budget = budget;
    t.seed = StreamSeed(Fnv1a64("reference ipop-cmaes"), 0);
    r.methods.push_back(Method("ipop-cmaes", PagmoTuner(o).Tune(problem, setup.gains.initial, t)));
  }
  // Each method's best, polished by BOBYQA; the methods run one after another, each
  // deterministic, so the campaign's bits do not depend on `threads`.
  for (ReferenceMethod& m : r.methods) {
    r.experiments += m.experiments;
    if (!std::isfinite(m.J)) continue;
    const TuneSummary s = Polish(setup, runner, m.rho, options.polish_budget_per_gain * n);
    r.experiments += s.experiments;
    if (s.best_J < m.J) {
      m.J = s.best_J;
      m.rho = s.best_rho;
    }
    m.experiments += s.experiments;
  }
  SettleReference(&r);
  // Two confirmation polishes from ρ* moved by ±5 % per gain (seeded signs): where they end
  // measures how sharply the basin pins J* down, whether or not another method reached it.
  Random signs(StreamSeed(Fnv1a64("reference confirmation"), 0));
  const GainVector best = r.rho_star;
  for (int k = 1; k <= 2; ++k) {
    GainVector start = best;
    for (Eigen::Index i = 0; i < start.size(); ++i) start[i] *= signs.Uniform() < 0.5 ? 0.95 : 1.05;
    ReferenceMethod m = PolishedMethod(setup, fmt::format("confirm-{}", k), setup.gains.box.Project(start), options);
    r.experiments += m.experiments;
    r.methods.push_back(std::move(m));
  }
  SettleReference(&r);
  if (!(r.J_star < r.J_design)) {
    throw std::runtime_error(fmt::format("the campaign's J* = {} is not below the design's median J = {}",
                                         r.J_star, r.J_design));
  }
  return r;
}

nlohmann::json ReferenceToJson(const InstanceReference& r) {
  nlohmann::json methods = nlohmann::json::array();
  for (const ReferenceMethod& m : r.methods) {
    methods.push_back({{"name", m.name}, {"J", Number(m.J)}, {"rho", ToVector(m.rho)}, {"experiments", m.experiments}});
  }
  return {{"problem", r.problem}, {"instance", r.instance}, {"key", r.key}, {"names", r.names},
          {"J_rho0", Number(r.J_rho0)}, {"J_ref", r.J_ref}, {"J_design", r.J_design},
          {"design_points", r.design_points},
          {"design_diverged", r.design_diverged}, {"J_star", r.J_star}, {"rho_star", ToVector(r.rho_star)},
          {"precision", r.precision}, {"confirmed_by", r.confirmed_by}, {"experiments", r.experiments},
          {"methods", methods}};
}

InstanceReference ReferenceFromJson(const nlohmann::json& j) {
  InstanceReference r;
  r.problem = j.at("problem").get<std::string>();
  r.instance = j.at("instance").get<int>();
  r.key = j.at("key").get<std::string>();
  if (r.key.size() != 16 || r.key.find_first_not_of("0123456789abcdef") != std::string::npos) {
    throw std::runtime_error(fmt::format("'key' = \"{}\" is not 16 hex digits", r.key));
  }
  if (r.instance < 1 || r.instance > 1000) throw std::runtime_error(fmt::format("'instance' = {} is not in 1 … 1000", r.instance));
  r.names = j.at("names").get<std::vector<std::string>>();
  if (r.names.empty() || r.names.size() > 64) throw std::runtime_error("'names' must hold 1 … 64 gains");
  r.J_rho0 = j.at("J_rho0").is_null() ? kInf : j.at("J_rho0").get<double>();
  r.J_ref = FiniteAt(j, "J_ref");
  r.J_design = FiniteAt(j, "J_design");
  r.J_star = FiniteAt(j, "J_star");
  r.precision = FiniteAt(j, "precision");
  r.rho_star = PositiveGains(j, "rho_star", r.names.size());
  r.design_points = j.at("design_points").get<int>();
  r.design_diverged = j.at("design_diverged").get<int>();
  r.confirmed_by = j.at("confirmed_by").get<int>();
  r.experiments = j.at("experiments").get<int>();
  if (!(r.J_star < r.J_ref) || !(r.J_star >= 0) || !(r.precision >= 0) ||
      !(r.precision < r.J_ref - r.J_star) || r.J_ref != std::min(r.J_design, kReferenceCap * r.J_star)) {
    throw std::runtime_error(fmt::format("J* = {}, J_ref = {}, J_design = {}, precision = {}: expected "
                                         "0 <= J* < J_ref = min(J_design, {} J*) and 0 <= precision < J_ref − J*",
                                         r.J_star, r.J_ref, r.J_design, r.precision, kReferenceCap));
  }
  if (r.design_points < 1 || r.design_diverged < 0 || r.design_diverged > r.design_points) {
    throw std::runtime_error("'design_points' / 'design_diverged' are out of range");
  }
  for (const auto& m : j.at("methods")) {
    ReferenceMethod method;
    method.name = m.at("name").get<std::string>();
    method.J = m.at("J").is_null() ? kInf : m.at("J").get<double>();
    method.rho = PositiveGains(m, "rho", r.names.size());
    method.experiments = m.at("experiments").get<int>();
    if (method.J < r.J_star) throw std::runtime_error(fmt::format("method '{}' has J below J*", method.name));
    r.methods.push_back(std::move(method));
  }
  return r;
}

std::string ReferenceFileText(const std::string& version, const std::vector<InstanceReference>& entries,
                              const ReferenceCampaignOptions& options) {
  nlohmann::json list = nlohmann::json::array();
  for (const InstanceReference& r : entries) list.push_back(ReferenceToJson(r));
  const nlohmann::json j = {
      {"about", "tunebench's certified references: J_ref, J*, ρ* and precision per suite instance "
                "(docs/tuners.md#grading). Made by `tunebench reference build`; change it only "
                "through `tunebench reference build` or `tunebench reference fold` and a new version."},
      {"version", version},
      {"created", UtcNow()},
      {"tunebench", BuildInfo()},
      {"campaign", {{"design_points", kDesignPoints}, {"grid_points", options.grid_points},
                    {"direct_budget_per_gain", options.direct_budget_per_gain},
                    {"cmaes_budget_per_gain", options.cmaes_budget_per_gain},
                    {"polish_budget_per_gain", options.polish_budget_per_gain}}},
      {"entries", list}};
  return j.dump(1) + "\n";
}

std::vector<InstanceReference> ReadReferenceFile(const std::string& text, std::string* version,
                                                 ReferenceCampaignOptions* campaign) {
  const nlohmann::json j = nlohmann::json::parse(text);
  *version = j.at("version").get<std::string>();
  if (campaign != nullptr && j.contains("campaign")) {
    const nlohmann::json& c = j.at("campaign");
    campaign->grid_points = c.value("grid_points", campaign->grid_points);
    campaign->direct_budget_per_gain = c.value("direct_budget_per_gain", campaign->direct_budget_per_gain);
    campaign->cmaes_budget_per_gain = c.value("cmaes_budget_per_gain", campaign->cmaes_budget_per_gain);
    campaign->polish_budget_per_gain = c.value("polish_budget_per_gain", campaign->polish_budget_per_gain);
  }
  if (version->empty() || version->size() > 32) throw std::runtime_error("'version' must be 1 … 32 characters");
  const auto& entries = j.at("entries");
  if (!entries.is_array() || entries.size() > kMaxReferenceEntries) {
    throw std::runtime_error(fmt::format("'entries' must be an array of at most {}", kMaxReferenceEntries));
  }
  std::vector<InstanceReference> out;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    try {
      out.push_back(ReferenceFromJson(entries[i]));
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("entry {}: {}", i, e.what()));
    }
    for (std::size_t k = 0; k + 1 < out.size(); ++k) {
      if (out[k].problem == out.back().problem && out[k].instance == out.back().instance) {
        throw std::runtime_error(fmt::format("entry {} repeats {} instance {}", i, out[k].problem, out[k].instance));
      }
    }
  }
  return out;
}

namespace {
struct Shipped {
  std::string version;
  std::vector<InstanceReference> entries;
};
std::unique_ptr<Shipped>& Override() {
  static std::unique_ptr<Shipped> file;
  return file;
}
const Shipped& LoadShipped() {
  if (Override()) return *Override();
  static const Shipped shipped = [] {
    Shipped s;
    try {
      s.entries = ReadReferenceFile(kShippedReferenceJson, &s.version);
    } catch (const std::exception& e) {
      throw ConfigError(fmt::format("the shipped reference (experiments/suite/reference/"
                                    "suite-reference.json, compiled in) is unusable: {}",
                                    e.what()));
    }
    for (InstanceReference& r : s.entries) r.source = "shipped " + s.version;
    return s;
  }();
  return shipped;
}
}  // namespace

void UseReferenceFile(const std::string& path) {
  auto file = std::make_unique<Shipped>();
  std::string text, error;
  if (!ReadInputFile(path, 64u << 20, &text, &error)) throw ConfigError(error);
  try {
    file->entries = ReadReferenceFile(text, &file->version);
  } catch (const std::exception& e) {
    throw ConfigError(fmt::format("reference file '{}' is unusable: {}", path, e.what()));
  }
  for (InstanceReference& r : file->entries) r.source = fmt::format("{} ({})", file->version, path);
  Override() = std::move(file);
}

void UseShippedReference() { Override().reset(); }

const std::string& ShippedReferenceVersion() { return LoadShipped().version; }
const std::vector<InstanceReference>& ShippedReferences() { return LoadShipped().entries; }

const InstanceReference* ShippedReference(const std::string& problem, int instance) {
  for (const InstanceReference& r : ShippedReferences()) {
    if (r.problem == problem && r.instance == instance) return &r;
  }
  return nullptr;
}

InstanceReference ResolveReference(const std::string& problem, int instance, const Config& config,
                                   const std::string& cache_dir, int threads, bool refresh,
                                   std::string* note) {
  Config clean = config;
  clean.noise.sigma_y = clean.noise.sigma_ydot = 0;
  const std::string key = InstanceKey(clean);
  if (problem != "config") {
    if (const InstanceReference* shipped = ShippedReference(problem, instance)) {
      if (shipped->key != key) {
        throw ConfigError(fmt::format(
            "the shipped reference of {} instance {} was made for another instance (key {} ≠ "
            "this build's {}): the instance generator changed, so the suite needs a new version "
            "and a new reference (`tunebench reference build`, docs/tuners.md#grading)",
            problem, instance, shipped->key, key));
      }
      return *shipped;
    }
  } else {
    for (const InstanceReference& r : ShippedReferences()) {
      if (r.key == key) return r;  // the configuration is a shipped instance (Config{} is paper 1)
    }
  }
  const fs::path file = fs::path(cache_dir) / fmt::format("reference-{}.json", key);
  if (!refresh && fs::exists(fs::symlink_status(file))) {
    try {
      std::string text, error;
      if (!ReadInputFile(file.string(), 1 << 20, &text, &error)) throw std::runtime_error(error);
      InstanceReference r = ReferenceFromJson(nlohmann::json::parse(text));
      if (r.key != key) throw std::runtime_error(fmt::format("its key {} is not the instance's {}", r.key, key));
      if (r.names != config.tuner.gains.names && !config.tuner.gains.names.empty()) {
        throw std::runtime_error("its gain names are not the instance's");
      }
      r.source = "local (" + file.string() + ")";
      return r;
    } catch (const std::exception& e) {
      if (note != nullptr) *note = fmt::format("reference cache '{}' could not be used ({}); recomputed", file.string(), e.what());
    }
  }
  const StudySetup setup = BuildSetup(clean);
  ReferenceCampaignOptions options;
  options.grid_points = config.compare.grid_points;
  InstanceReference r = ComputeReference(
      setup, options, threads, ReportProgress(fmt::format("reference campaign for {} instance {}", problem, instance)));
  r.problem = problem;
  r.instance = instance;
  if (r.names != setup.gains.names) throw std::logic_error("reference: gain names");
  WriteFileAtomically(file, ReferenceToJson(r).dump(1) + "\n");
  r.source = "local (" + file.string() + ")";
  return r;
}

}  // namespace tunebench
