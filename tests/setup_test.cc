// The one builder (experiments/setup): any controller, gain spaces of any size with names,
// tuner options declared once, run ids that hash values only, tidy merged results, and the
// paper's reproduction pinned to the numbers it gave before the builder existed.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <toml++/toml.h>
#include <unistd.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/reproduce.h"
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"
#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "tests/golden/golden.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/registry.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string SetupError(const Config& config) {
  try {
    CheckSetup(config);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string ParseError(const std::string& toml) {
  try {
    ParseConfig(toml, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

bool SameTrace(const Trace& a, const Trace& b) {
  return a.num_recorded == b.num_recorded && a.y == b.y && a.ydot == b.ydot && a.tau == b.tau &&
         a.w == b.w;
}

Trace RunAt(const ExperimentRunner& runner, const GainVector& gains) {
  ExperimentInput in;
  in.gains = gains;
  Trace t;
  runner.Run(in, &t);
  return t;
}

GainVector Vec(std::initializer_list<double> v) {
  GainVector g(static_cast<Eigen::Index>(v.size()));
  int i = 0;
  for (double x : v) g[i++] = x;
  return g;
}

// ---------------------------------------------------------------------------------- builder

TEST(SetupTest, DefaultIsThePaperProblem) {
  const StudySetup s = BuildSetup(Config{});
  EXPECT_EQ(s.controller->name(), "robust");
  EXPECT_THAT(s.gains.names, ElementsAre("kp", "kd"));
  EXPECT_EQ(s.gains.initial, Vec({40.0, 0.1}));
  EXPECT_EQ(s.gains.box.lower, Vec({1.0, 0.01}));
  EXPECT_EQ(s.gains.box.upper, Vec({1000.0, 100.0}));
  EXPECT_EQ(s.experiment->num_samples(), 12566);
  EXPECT_TRUE(s.lambda.calibrated);
  golden::ExpectRel(s.lambda.value, golden::Values().at("canonical").at("lambda").at("value"),
                    golden::RelTol(), "the reproduction's λ");
  EXPECT_FALSE(s.MakeProblem(10).noisy());
  EXPECT_NEAR(s.CleanJ(s.gains.initial), 2.52, 1e-12);
}

// λ is the criterion's, resolved from a noise-free experiment whatever noise the study has; the
// Problem's noisy flag comes from its runner.
TEST(SetupTest, NoiseNeverMovesLambdaAndTheProblemKnowsItIsNoisy) {
  Config noisy;
  noisy.noise.sigma_y = noisy.noise.sigma_ydot = 4e-3;
  noisy.noise.seed = 7;
  const StudySetup s = BuildSetup(noisy);
  EXPECT_TRUE(s.MakeProblem(10).noisy());
  EXPECT_TRUE(s.runner->noisy());
  EXPECT_FALSE(s.clean_runner->noisy());
  EXPECT_EQ(s.lambda.value, BuildSetup(Config{}).lambda.value);
  // The noisy runner differs from the clean one; the clean one is the noise-free experiment.
  EXPECT_FALSE(SameTrace(RunAt(*s.runner, s.gains.initial), RunAt(*s.clean_runner, s.gains.initial)));
  EXPECT_TRUE(SameTrace(RunAt(*s.clean_runner, s.gains.initial),
                        RunAt(*BuildSetup(Config{}).runner, s.gains.initial)));
}

TEST(SetupTest, ArcDeclaresItsGainsAndRunsThemAsItsOptionsDid) {
  Config config;
  config.controller.kind = "arc";
  const StudySetup s = BuildSetup(config);
  EXPECT_THAT(s.gains.names, ElementsAre("kappa", "k1", "k2", "epsilon"));
  EXPECT_EQ(s.gains.initial, Vec({5.0, 1.0, 0.1, 0.1}));
  EXPECT_EQ(s.gains.box.lower, Vec({0.5, 0.1, 0.01, 0.01}));
  EXPECT_EQ(s.gains.box.upper, Vec({50.0, 10.0, 1.0, 1.0}));
  // The gains path gives exactly the trace of an ArcController built with the same options.
  const Scenario scenario = PaperScenario();
  const auto arc = std::make_shared<ArcController>(scenario.system, 1, ArcController::Options{});
  const Experiment direct(scenario, arc, SimulationOptions{});
  ExperimentInput in;
  in.gains = Vec({5.0, 1.0, 0.1, 0.1});
  EXPECT_TRUE(SameTrace(direct.Run(in), RunAt(*s.runner, s.gains.initial)));
  // And each gain acts: changing κ changes the trace.
  EXPECT_FALSE(SameTrace(RunAt(*s.runner, Vec({10.0, 1.0, 0.1, 0.1})), RunAt(*s.runner, s.gains.initial)));
}

TEST(SetupTest, PerConstraintGainsEqualSharedOnesWhenEqual) {
  Config shared;
  shared.scenario.constraint = "swinging_link";
  shared.scenario.initial_q = {0.05, -0.1};
  Config per = shared;
  per.controller.options.Table<RobustController::Options>("robust").layout = RobustController::Layout::kPerConstraint;
  const StudySetup a = BuildSetup(shared), b = BuildSetup(per);
  EXPECT_THAT(b.gains.names, ElementsAre("kp_1", "kd_1", "kp_2", "kd_2"));
  EXPECT_EQ(b.gains.initial, Vec({40.0, 0.1, 40.0, 0.1}));
  EXPECT_TRUE(SameTrace(RunAt(*a.runner, Vec({30.0, 0.7})), RunAt(*b.runner, Vec({30.0, 0.7, 30.0, 0.7}))));
  EXPECT_FALSE(SameTrace(RunAt(*a.runner, Vec({30.0, 0.7})), RunAt(*b.runner, Vec({30.0, 0.7, 5.0, 2.0}))));
}

// tuner.gains.names tunes a subset, in the controller's order; the others keep their values.
TEST(SetupTest, ASubsetOfGainsIsTunedAndTheRestHeld) {
  Config config;
  config.controller.kind = "arc";
  config.controller.options.Table<ArcController::Options>("arc").k2 = 0.2;
  config.tuner.gains.names = {"epsilon", "kappa"};
  const StudySetup s = BuildSetup(config);
  EXPECT_THAT(s.gains.names, ElementsAre("kappa", "epsilon"));
  EXPECT_EQ(s.gains.Full(Vec({7.0, 0.3})), Vec({7.0, 1.0, 0.2, 0.3}));
  EXPECT_TRUE(SameTrace(RunAt(*s.runner, Vec({7.0, 0.3})),
                        RunAt(*BuildSetup([&] {
                               Config all = config;
                               all.tuner.gains.names.clear();
                               return all;
                             }()).runner,
                            Vec({7.0, 1.0, 0.2, 0.3}))));
}

TEST(SetupTest, BadGainSpacesNameTheKeyTheValueAndTheExpectation) {
  Config c;
  c.tuner.gains.lower = {1.0, 0.01, 3.0};
  EXPECT_THAT(SetupError(c), HasSubstr("'tuner.gains.lower' = [1, 0.01, 3] is invalid: expected 2 values"));
  c = Config{};
  c.controller.kind = "arc";
  c.tuner.gains.names = {"kappa", "kp"};
  EXPECT_THAT(SetupError(c), HasSubstr("'tuner.gains.names'"));
  EXPECT_THAT(SetupError(c), HasSubstr("\"kappa\", \"k1\", \"k2\", \"epsilon\""));
  c.tuner.gains.names = {"kappa", "kappa"};
  EXPECT_THAT(SetupError(c), HasSubstr("each name once"));
  c = Config{};
  c.tuner.gains.lower = {10.0, 0.01};
  c.tuner.gains.upper = {5.0, 100.0};
  EXPECT_THAT(SetupError(c), HasSubstr("'tuner.gains.lower / tuner.gains.upper' = [10, 5] for gain 'kp'"));
  c = Config{};
  c.tuner.gains.lower = {-1.0, 0.01};
  EXPECT_THAT(SetupError(c), HasSubstr("linear"));
  c.tuner.gains.scale = {"linear", "log"};
  c.tuner.gains.start_lower = {0.0, 0.05};
  // A linear box that reaches kp <= 0 would fail every experiment: refused before any runs.
  EXPECT_THAT(SetupError(c), HasSubstr("'tuner.gains.lower' = [-1, 0.01] is invalid: expected a gain "
                                       "box of gains controller 'robust' accepts: gain kp = -1"));
  c.tuner.gains.lower = {1e-3, 0.01};
  c.tuner.gains.start_lower = {1e-3, 0.05};
  EXPECT_EQ(SetupError(c), "");
  c = Config{};
  c.tuner.gains.start_upper = {2000.0, 0.2};
  EXPECT_THAT(SetupError(c), HasSubstr("start box inside the gain box"));
  c = Config{};
  c.tuner.initial_gains = {0.5, 0.1};
  EXPECT_THAT(SetupError(c), HasSubstr("'tuner.initial_gains' = [0.5, 0.1] is invalid"));
  c.tuner.initial_gains = {40.0};
  EXPECT_THAT(SetupError(c), HasSubstr("one per tuned gain"));
  c = Config{};
  c.controller.gains = {1.0, 2.0, 3.0};
  EXPECT_THAT(SetupError(c), HasSubstr("'controller.gains' = [1, 2, 3] is invalid: expected 2 values"));
  EXPECT_THAT(ParseError("[tuner.gains]\nscale = [\"cubic\", \"log\"]\n"),
              HasSubstr("'tuner.gains.scale' = \"cubic\""));
}

TEST(SetupTest, IftRefusesGainSpacesItsFiltersDoNotFit) {
  Config config;
  config.controller.kind = "arc";
  const StudySetup s = BuildSetup(config);
  try {
    MakeTunerFor("ift", config, s.gains.box);
    FAIL() << "ift accepted ARC's gains";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("[kappa, k1, k2, epsilon]"));
  }
  EXPECT_NO_THROW(MakeTunerFor("nlopt-ln_bobyqa", config, s.gains.box));
}

// tunebench tune --controller arc: a tuning run of ARC's gains, with the gains named in files.
TEST(SetupTest, ArcIsTunedAndItsFilesNameItsGains) {
  Config config;
  config.controller.kind = "arc";
  config.tuner.kind = "nlopt-ln_bobyqa";
  config.tuner.budget = 6;
  config.scenario.period = 1.0;
  const fs::path dir = fs::temp_directory_path() / ("tunebench-arc-run-" + std::to_string(::getpid()));
  const TuningRunResult r = RunTuning(config, dir.string());
  EXPECT_EQ(r.experiments, 6);
  EXPECT_EQ(r.reason, "budget");
  std::ifstream in(dir / "experiments.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "run_id,tuner,experiment,kappa,k1,k2,epsilon,injected,completed,J,J_tracking,J_effort,best_J");
  fs::remove_all(dir);
}

// -------------------------------------------------------------------- options declared once

// Checks each key a tuner's VisitFields declares against the documented default file.
struct DocumentedDefaults {
  const toml::table& doc;
  std::string prefix;
  std::vector<std::string> problems;
  int fields = 0;
  const toml::node* Node(std::string_view key) {
    ++fields;
    const toml::node* n = doc.at_path(prefix + "." + std::string(key)).node();
    if (n == nullptr) problems.push_back(prefix + "." + std::string(key) + " is not documented");
    return n;
  }
  void Field(std::string_view key, double* v, std::string_view) {
    if (const auto* n = Node(key); n && n->value<double>() != *v) problems.push_back(std::string(key));
  }
  void Field(std::string_view key, int* v, std::string_view) {
    if (const auto* n = Node(key); n && n->value<std::int64_t>() != *v) problems.push_back(std::string(key));
  }
  void Field(std::string_view key, bool* v, std::string_view) {
    if (const auto* n = Node(key); n && n->value<bool>() != *v) problems.push_back(std::string(key));
  }
  template <class E>
  void Choice(std::string_view key, E* v, const std::vector<std::pair<std::string, E>>& choices,
              std::string_view) {
    const auto* n = Node(key);
    if (n == nullptr) return;
    for (const auto& [name, e] : choices) {
      if (e == *v && n->value<std::string>() != name) problems.push_back(std::string(key));
    }
  }
};

template <class Options>
void ExpectDocumented(const std::string& section) {
  const toml::table doc = toml::parse(ToToml(Config{}));
  Options defaults;
  DocumentedDefaults check{doc, section, {}, 0};
  defaults.VisitFields(check);
  EXPECT_GT(check.fields, 0) << section;
  EXPECT_TRUE(check.problems.empty()) << section << ": " << ::testing::PrintToString(check.problems);
}

TEST(TunerOptionsTest, TheDocumentedDefaultsAreTheStructs) {
  ExpectDocumented<IftTuner::Options>("tuner.ift");
  ExpectDocumented<NloptTuner::Options>("tuner.nlopt");
  ExpectDocumented<CeresTuner::Options>("tuner.ceres");
  ExpectDocumented<SpsaTuner::Options>("tuner.spsa");
  ExpectDocumented<RandomSearchTuner::Options>("tuner.random");
}

TEST(TunerOptionsTest, TheRegistryHandsEachTunerItsConfiguredOptions) {
  const Config config = ParseConfig(
      "[tuner.ift]\nstep_a = 0.7\nthird_experiment = \"always\"\n[tuner.nlopt]\ninitial_step = 0.3\n"
      "[tuner.ceres]\nrelative_step = 1e-6\n[tuner.spsa]\nfirst_step = 0.25\n"
      "[tuner.random]\ninclude_initial = false\n",
      "test.toml");
  const auto ift = MakeTuner("ift", config);
  EXPECT_EQ(dynamic_cast<const IftTuner&>(*ift).options().step_a, 0.7);
  EXPECT_EQ(dynamic_cast<const IftTuner&>(*ift).options().third_experiment, IftTuner::ThirdExperiment::kAlways);
  EXPECT_EQ(dynamic_cast<const NloptTuner&>(*MakeTuner("nlopt-ln_sbplx", config)).options().initial_step, 0.3);
  EXPECT_EQ(dynamic_cast<const NloptTuner&>(*MakeTuner("nlopt-ln_sbplx", config)).options().algorithm, "LN_SBPLX");
  EXPECT_EQ(dynamic_cast<const CeresTuner&>(*MakeTuner("ceres-dogleg", config)).options().relative_step, 1e-6);
  EXPECT_EQ(dynamic_cast<const SpsaTuner&>(*MakeTuner("spsa", config)).options().first_step, 0.25);
  EXPECT_FALSE(dynamic_cast<const RandomSearchTuner&>(*MakeTuner("random", config)).options().include_initial);
}

TEST(TunerOptionsTest, EveryTunersOptionsAreValidatedWhenTheConfigIsRead) {
  EXPECT_THAT(ParseError("[tuner.spsa]\nalpha = 2.0\n"), HasSubstr("'tuner.spsa.alpha' = 2"));
  EXPECT_THAT(ParseError("[tuner.nlopt]\ninitial_step = 0.0\n"), HasSubstr("'tuner.nlopt.initial_step' = 0"));
  EXPECT_THAT(ParseError("[tuner.ceres]\nrelative_step = 0.9\n"), HasSubstr("'tuner.ceres.relative_step' = 0.9"));
  EXPECT_THAT(ParseError("[tuner.ift]\ninjection_scale = 0.0\n"), HasSubstr("'tuner.ift.injection_scale' = 0"));
  EXPECT_THAT(ParseError("[tuner.ift]\ngradient = \"exact\"\n"),
              HasSubstr("'tuner.ift.gradient' = \"exact\" is invalid: expected one of \"corrected\", \"paper\""));
}

// ------------------------------------------------------------------------------- run ids

TEST(RunIdTest, DocumentationAndKeyOrderDoNotChangeIt) {
  const Config a = ParseConfig("# one comment\n[tuner]\nbudget = 50\nseed = 3\n[noise]\nsigma_y = 0.001\n", "a");
  const Config b = ParseConfig("[noise]\nsigma_y = 1e-3  # another\n\n[tuner]\nseed = 3\nbudget = 50\n", "b");
  EXPECT_EQ(RunId(a), RunId(b));
  const std::string canonical = CanonicalValues(Config{});
  EXPECT_EQ(canonical.find('#'), std::string::npos);  // no documentation in what is hashed
  EXPECT_EQ(canonical.find("first step in log units"), std::string::npos);
  EXPECT_THAT(canonical, HasSubstr("tuner.ift.step_p = 2\n"));
  // Only the chosen kinds' tables: another tuner's or controller's options change no run id.
  EXPECT_EQ(canonical.find("tuner.spsa."), std::string::npos);
  EXPECT_EQ(canonical.find("controller.arc."), std::string::npos);
  EXPECT_EQ(canonical.find("scenario.swinging_link."), std::string::npos);
  Config other;
  other.tuner.options.Table<SpsaTuner::Options>("spsa").first_step = 0.25;
  EXPECT_EQ(RunId(other), RunId(Config{}));
  other.tuner.kind = "spsa";
  EXPECT_THAT(CanonicalValues(other), HasSubstr("tuner.spsa.first_step = 0.25\n"));
}

// Perturbs the k-th field VisitConfig reaches, whatever its type.
struct PerturbOne {
  int target, index = 0;
  bool done = false;
  void Section(std::string_view, std::string_view) {}
  bool Mine() { return index++ == target && (done = true); }
  void Field(std::string_view, double* v, std::string_view) { if (Mine()) *v += 1.0; }
  void Field(std::string_view, int* v, std::string_view) { if (Mine()) *v += 1; }
  void Field(std::string_view, std::uint64_t* v, std::string_view) { if (Mine()) *v += 1; }
  void Field(std::string_view, bool* v, std::string_view) { if (Mine()) *v = !*v; }
  void Field(std::string_view, std::string* v, std::string_view) { if (Mine()) *v += "x"; }
  void Field(std::string_view, std::vector<double>* v, std::string_view) { if (Mine()) v->push_back(1.0); }
  void Field(std::string_view, std::vector<std::string>* v, std::string_view) { if (Mine()) v->push_back("x"); }
  void Field(std::string_view, LambdaSetting* v, std::string_view) {
    if (Mine()) *v = LambdaSetting{!v->calibrated, v->value + 1};
  }
  template <class E>
  void Choice(std::string_view, E* v, const std::vector<std::pair<std::string, E>>& choices, std::string_view) {
    if (Mine()) *v = choices[0].second == *v ? choices[1].second : choices[0].second;
  }
};

TEST(RunIdTest, EveryValueChangesIt) {
  const std::string base = RunId(Config{});
  std::set<std::string> ids = {base};
  int fields = 0;
  for (int k = 0;; ++k) {
    Config c;
    PerturbOne p{k};
    VisitConfig(p, c, /*active_only=*/true);  // what the id hashes: the core and the chosen tables
    if (!p.done) break;
    ++fields;
    EXPECT_TRUE(ids.insert(RunId(c)).second) << "changing field " << k << " did not give a new id";
  }
  EXPECT_GT(fields, 50);
}

// ------------------------------------------------------------------------- tidy outputs

TEST(MergeTest, RunsCsvHasOneColumnPerAxisAndGainsByName) {
  const fs::path dir = fs::temp_directory_path() / ("tunebench-merge-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream study(dir / "study.toml");
    study << "name = \"tiny\"\nrepetitions = 2\n[config.scenario]\nperiod = 0.5\n"
             "[config.tuner]\nkind = \"random\"\nbudget = 3\n"
             "[[axes]]\nkey = \"tuner.random.include_initial\"\nvalues = [true, false]\n";
  }
  const Study study = LoadStudy((dir / "study.toml").string());
  ASSERT_EQ(study.runs.size(), 4u);
  SweepOptions o;
  o.out_dir = (dir / "out").string();
  o.threads = 1;
  o.progress = false;
  RunSweep(study, o);
  EXPECT_EQ(MergeRuns({o.out_dir}, o.out_dir), 4);
  std::ifstream in(dir / "out" / "runs.csv");
  std::string header, row;
  std::getline(in, header);
  EXPECT_EQ(header, "run_id,repetition,status,tuner,tuner.random.include_initial,reason,experiments,"
                    "iterations,final_J,best_J,best_kp,best_kd");
  int rows = 0;
  while (std::getline(in, row)) {
    ++rows;
    EXPECT_THAT(row, ::testing::ContainsRegex(",complete,random,(true|false),budget,3,"));
  }
  EXPECT_EQ(rows, 4);
  fs::remove_all(dir);
}

// ------------------------------------------- the paper's numbers, as before the builder

// The reproduction's numbers are in tests/golden/values.json ("reproduce", and the ground truth
// under "ground_truth"), pinned to its rel_tol of 1e-9: they are what `tunebench reproduce`
// printed before experiments/setup existed (commit c302631; this test pinned them bit for bit
// until issue 14), so the refactor changed no bit of the reproduction. 1e-9 rather than bits lets
// a faster inner loop reorder its arithmetic (~1e-13) without re-pinning; a move beyond ~1e-12 is
// a bug to find, not a value to update.
TEST(ReproducePinTest, TheReproductionGivesThePinnedNumbers) {
  ReproduceOptions options;
  options.figures = false;
  // A cache of its own: computed here (cold), never one from an earlier build.
  const std::filesystem::path cache =
      std::filesystem::temp_directory_path() / ("tunebench-reproduce-truth-" + std::to_string(::getpid()));
  std::filesystem::remove_all(cache);
  options.truth_dir = cache.string();
  const ReproductionResult r = ComputeReproduction(Config{}, options);
  std::filesystem::remove_all(cache);
  const nlohmann::json& g = golden::Values();
  const double tol = golden::RelTol();
  golden::ExpectRel(r.setup->lambda.value, g.at("canonical").at("lambda").at("value"), tol, "λ");
  const nlohmann::json& runs = g.at("reproduce").at("runs");
  ASSERT_EQ(runs.size(), r.runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const int p = runs[i].at("p").get<int>();
    ASSERT_EQ(r.runs[i].p, p);
    const auto& trace = r.runs[i].summary.trace;
    ASSERT_EQ(trace.size(), 51u) << "p = " << p;
    for (const nlohmann::json& it : runs[i].at("iterations")) {
      const auto k = it.at("i").get<std::size_t>();
      const std::string at = "p = " + std::to_string(p) + ", iteration " + std::to_string(k);
      golden::ExpectRel(trace[k].J, it.at("J"), tol, "J at " + at);
      if (it.contains("rho")) {
        for (int j = 0; j < 2; ++j) golden::ExpectRel(trace[k].rho[j], it.at("rho")[j], tol, "ρ at " + at);
      }
    }
  }
  // The landscape is the ground truth's procedure (40 × 40 grid + compass polish).
  const nlohmann::json& truth = g.at("ground_truth");
  golden::ExpectRel(r.landscape.best_J, truth.at("J_star"), tol, "J*");
  for (int j = 0; j < 2; ++j) {
    golden::ExpectRel(r.landscape.best_rho[j], truth.at("rho_star")[j],
                      truth.at("rho_star_rel_tol").get<double>(), "ρ*");
  }
  EXPECT_EQ(r.landscape.experiments, truth.at("experiments").get<int>());
  const nlohmann::json& rep = g.at("reproduce");
  golden::ExpectRel(r.ratio, rep.at("paper_gains_ratio"), tol, "J(paper's ρ8)/J(ρ0)");
  golden::ExpectRel(r.comparison.metrics[1].rms_error_late, rep.at("tuned_late_rms"), tol,
                    "late RMS error of the tuned controller");
  golden::ExpectRel(r.comparison.metrics[2].rms_error, rep.at("arc_rms"), tol, "ARC's RMS error");
}

}  // namespace
}  // namespace tunebench
