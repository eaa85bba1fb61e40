// Grades a benchmarking reviewer would accept (issue 20): one fixed scale per instance from the
// shipped reference, the same grade for the same run in any study, rankings on common ground,
// no NaN with diverging starts, COCO's simulated restarts and exact ECDF areas, the suite's
// interior optima and frozen instances, and every tuner table reaching suite instances.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <set>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/setup/setup.h"
#include "experiments/studies/coco.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/reference.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "tests/golden/golden.h"
#include "tuners/bo/bo_tuner.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
constexpr double kInf = std::numeric_limits<double>::infinity();

fs::path TempDir(const std::string& what) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("tunebench-{}-{}", what, ::getpid());
  fs::remove_all(dir);
  return dir;
}

CompareOptions Quiet(const fs::path& dir) {
  CompareOptions o;
  o.out_dir = (dir / "out").string();
  o.truth_dir = (dir / "truth").string();
  o.threads = 2;
  o.figures = false;
  return o;
}

const CompareRun& FindRun(const CompareResult& r, const std::string& problem, int instance,
                          const std::string& tuner, int repetition) {
  for (const CompareRun& run : r.runs) {
    const CompareInstance& inst = r.instances[run.instance];
    if (inst.problem == problem && inst.instance == instance && run.tuner == tuner && run.repetition == repetition) return run;
  }
  throw std::runtime_error("run not found");
}

std::vector<double> Gaps(const CompareResult& r, const CompareRun& run) {
  std::vector<double> g;
  for (double J : run.recommended_clean) g.push_back(r.Gap(run, J));
  return g;
}

// ------------------------------------------------------------------ COCO, worked by hand

TEST(CocoGradingTest, FiftyOneTargetsFromTenToTheTwo) {
  const std::vector<double> t = CocoTargets();
  ASSERT_EQ(t.size(), 51u);
  EXPECT_DOUBLE_EQ(t.front(), 100.0);
  EXPECT_DOUBLE_EQ(t[10], 1.0);
  EXPECT_NEAR(t.back(), 1e-8, 1e-22);
}

// The exact area of a step function in log e: one pair hit at e = 2 of budget 4 is 1 from 2 on,
// so the area is log(4/2)/log 4 = 1/2; both forms (curve, contributions) agree.
TEST(CocoGradingTest, EcdfAreaIsTheExactAreaOfTheStepFunction) {
  EcdfRuns in;
  in.Add(CocoRun{{1.0, 0.05, 0.05, 0.05}}, 0, {0.1}, 1, 4);
  const auto c = EcdfContributions(in);
  const std::vector<const EcdfContribution*> all = {&c[0]};
  const std::vector<double> ecdf = RuntimeEcdf(all, 4);
  EXPECT_THAT(ecdf, ::testing::ElementsAre(0.0, 1.0, 1.0, 1.0));
  EXPECT_NEAR(EcdfArea(ecdf), 0.5, 1e-15);
  EXPECT_NEAR(EcdfArea(all), 0.5, 1e-15);
  // The old trapezoid rule gave (0.5 log 2 + log 1.5 + log 4/3)/log 4 ≈ 0.75 here.
}

// A run that stopped after 2 of 10 experiments without hitting restarts (in simulation) from its
// group: the only other run hits at 3, so the pair is solved at 2 + 3 = 5 on every draw.
TEST(CocoGradingTest, SimulatedRestartsContinueRunsThatStoppedEarly) {
  EcdfRuns in;
  in.Add(CocoRun{{1.0, 1.0}}, 0, {0.1}, 11, 10);                   // stopped at 2
  in.Add(CocoRun{{1.0, 1.0, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01}}, 0, {0.1}, 12, 10);
  in.Add(CocoRun{{1.0, 1.0}}, 1, {0.1}, 13, 10);                   // alone in its group: never
  const auto c = EcdfContributions(in);
  // Each draw from group 0 is run 0 (no hit: +2 experiments) or run 1 (hit 3 experiments on),
  // each with probability 1/2: hits at 2 + 3 = 5, 7 or 9 with probabilities 1/2, 1/4, 1/8, and
  // none within 10 otherwise (expected share 7/8; 32 seeded draws estimate it).
  double total = 0;
  for (std::size_t e = 0; e < c[0].hits.size(); ++e) {
    total += c[0].hits[e];
    if (e != 5 && e != 7 && e != 9) {
      EXPECT_EQ(c[0].hits[e], 0.0) << e;
    }
  }
  EXPECT_NEAR(total, 0.875, 0.1);
  EXPECT_NEAR(c[0].hits[5], 0.5, 0.2);
  EXPECT_EQ(c[1].hits[3], 1.0);
  double never = 0;
  for (double h : c[2].hits) never += h;
  EXPECT_EQ(never, 0.0);
  // The same seeds give the same bits.
  const auto again = EcdfContributions(in);
  EXPECT_EQ(again[0].hits, c[0].hits);
}

// ------------------------------------------------------------- the shipped reference

// Base problems whose instances are graded on a local campaign (no shipped entry yet).
const std::set<std::string> kShippedWithoutReference = {};

TEST(ReferenceTest, EveryShippedEntryValidatesAndCoversTheSuite) {
  ASSERT_FALSE(ShippedReferences().empty()) << "no shipped reference";
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.base != p.name) continue;
    // Instances 1–15 of the two-link problems, the default suite's 1–5 of the serial arms
    // (docs/tuners.md#benchmark-suite); kShippedWithoutReference lists what is graded locally.
    const bool serial = ProblemId(p.name) > 12;
    if (serial && kShippedWithoutReference.count(p.name)) continue;
    for (int i = 1; i <= (serial ? 5 : 15); ++i) {
      const InstanceReference* r = ShippedReference(p.name, i);
      ASSERT_NE(r, nullptr) << p.name << " " << i;
      EXPECT_LT(r->J_star, r->J_ref);
      EXPECT_GE(r->J_star, 0.0);
      EXPECT_LE(r->GapPrecision(), 1e-2) << p.name << " " << i << ": the reference cannot grade finely";
      // ρ* reruns to J* (the shipped numbers are this build's bits).
      const StudySetup s = BuildSetup(InstanceConfig(p, i));
      if (i <= 2) {
        EXPECT_EQ(s.CleanJ(r->rho_star), r->J_star) << p.name << " " << i;
      }
    }
  }
}

// A file read back is verified by value: a J* above J_ref, a wrong key form or a negative
// precision is refused with the field named.
TEST(ReferenceTest, ADamagedReferenceFileIsRefusedNamingTheField) {
  const InstanceReference good = *ShippedReference("paper", 1);
  auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = ReferenceToJson(good);
    edit(j);
    return nlohmann::json{{"version", "t"}, {"entries", {j}}}.dump();
  };
  std::string version;
  EXPECT_NO_THROW(ReadReferenceFile(with([](nlohmann::json&) {}), &version));
  const std::vector<std::pair<std::function<void(nlohmann::json&)>, std::string>> cases = {
      {[](nlohmann::json& j) { j["J_star"] = 1e9; }, "expected 0 <= J* < J_ref"},
      {[](nlohmann::json& j) { j["key"] = "xyz"; }, "'key'"},
      {[](nlohmann::json& j) { j["precision"] = -1; }, "precision"},
      {[](nlohmann::json& j) { j["rho_star"] = {1.0}; }, "'rho_star' has 1 values"},
      {[](nlohmann::json& j) { j["J_ref"] = nullptr; }, "'J_ref'"},
  };
  for (const auto& [edit, message] : cases) {
    try {
      ReadReferenceFile(with(edit), &version);
      ADD_FAILURE() << message;
    } catch (const std::exception& e) {
      EXPECT_THAT(e.what(), HasSubstr(message));
    }
  }
}

// ------------------------------------------------------------------ grading in studies

// The same run gets the same grades in any study: DIRECT-L ignores ρ0, so its run is the same in
// a study with other starts (another compare.seed) and other tuners — and so are its gaps, now
// that the scale is the instance's and not the run's start. Random search's repetition 0 is the
// same run in two studies with different tuner sets: the same gaps.
TEST(GradingTest, TheSameRunGetsTheSameGradesInAnyStudy) {
  const fs::path dir = TempDir("same-grade");
  Config a, b;
  a.compare.tuners = {"nlopt-gn_direct_l", "random"};
  b.compare.tuners = {"nlopt-gn_direct_l", "random", "nlopt-ln_bobyqa"};
  a.compare.repetitions = b.compare.repetitions = 1;
  a.compare.budget = b.compare.budget = 12;
  b.compare.seed = 7;  // other starts
  CompareOptions o = Quiet(dir);
  o.problems = {"paper", "arc"};
  o.instances = {2};
  const CompareResult ra = RunCompareStudy(a, o), rb = RunCompareStudy(b, o);
  for (const std::string problem : {"paper", "arc"}) {
    const CompareRun &da = FindRun(ra, problem, 2, "nlopt-gn_direct_l", 0),
                     &db = FindRun(rb, problem, 2, "nlopt-gn_direct_l", 0);
    EXPECT_NE(da.rho0, db.rho0) << "the studies should start elsewhere";
    EXPECT_EQ(Gaps(ra, da), Gaps(rb, db)) << problem;
  }
  Config c = b;
  c.compare.seed = 0;
  const CompareResult rc = RunCompareStudy(c, o);
  EXPECT_EQ(Gaps(ra, FindRun(ra, "arc", 2, "random", 0)), Gaps(rc, FindRun(rc, "arc", 2, "random", 0)));
  // The scale is the shipped one, not lowered by the runs.
  for (const CompareInstance& inst : rb.instances) {
    EXPECT_EQ(inst.reference.J_star, ShippedReference(inst.base, inst.instance)->J_star);
    EXPECT_EQ(inst.reference.J_ref, ShippedReference(inst.base, inst.instance)->J_ref);
  }
  fs::remove_all(dir);
}

// A study never lowers J*: against a reference whose J* is deliberately too high, the runs that
// beat it are reported (tuner, repetition, ρ, J) and the grading keeps the reference's J*.
TEST(GradingTest, ARunThatBeatsTheReferenceIsReportedNotFolded) {
  const fs::path dir = TempDir("beaten");
  fs::create_directories(dir);
  InstanceReference weak = *ShippedReference("paper", 1);
  weak.J_star = 0.6 * weak.J_ref;  // far above the true optimum
  weak.precision = 1e-12;
  weak.J_ref = std::min(weak.J_design, kReferenceCap * weak.J_star);
  weak.methods.clear();
  const std::string file = (dir / "weak.json").string();
  std::ofstream(file) << ReferenceFileText("test-weak", {weak}, ReferenceCampaignOptions{});
  UseReferenceFile(file);
  Config config;
  config.compare.tuners = {"nlopt-ln_bobyqa"};
  config.compare.repetitions = 1;
  config.compare.budget = 30;
  CompareOptions o = Quiet(dir);
  o.problems = {"paper"};
  const CompareResult r = RunCompareStudy(config, o);
  EXPECT_EQ(r.instances[0].reference.J_star, weak.J_star);
  ASSERT_EQ(r.beaters.size(), 1u);
  EXPECT_EQ(r.beaters[0].tuner, "nlopt-ln_bobyqa");
  EXPECT_LT(r.beaters[0].J, weak.J_star);
  EXPECT_EQ(BuildSetup(InstanceConfig(FindProblem("paper"), 1)).CleanJ(r.beaters[0].rho), r.beaters[0].J);
  WriteCompareResults(r, config, o);
  std::ifstream in(fs::path(o.out_dir) / "beaten_reference.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_THAT(row, HasSubstr("paper,1,nlopt-ln_bobyqa,0,"));
  UseShippedReference();
  EXPECT_EQ(ShippedReferenceVersion(), "v5");
  fs::remove_all(dir);
}

// `compare --problems paper,arc --tuners ift-lm,random`: IFT cannot tune ARC's four gains, so
// it is ranked on dimension 2 (paper) only and marked not applicable over all problems.
TEST(GradingTest, RankingsAreOnCommonGround) {
  const fs::path dir = TempDir("common-ground");
  Config config;
  config.compare.tuners = {"ift-lm", "random"};
  config.compare.repetitions = 1;
  config.compare.budget = 10;
  CompareOptions o = Quiet(dir);
  o.problems = {"paper", "arc"};
  o.instances = {1, 2};
  const CompareResult r = RunCompareStudy(config, o);
  int checked = 0;
  for (const RankEntry& e : r.ranking) {
    if (e.tuner == "ift-lm" && e.scope == "all problems") {
      EXPECT_FALSE(e.applicable);
      EXPECT_EQ(e.problems, 1);
      ++checked;
    }
    if (e.tuner == "ift-lm" && e.scope == "dimension 2") {
      EXPECT_TRUE(e.applicable);
      ++checked;
    }
    if (e.tuner == "random") {
      EXPECT_TRUE(e.applicable) << e.scope;
      EXPECT_GE(e.rank_hi, e.rank_lo);
    }
  }
  EXPECT_EQ(checked, 2);
  fs::remove_all(dir);
}

// A tuner whose first experiments diverge (the swinging-link box's upper corner: every gain at
// its upper bound) and then re-measures ρ0: gaps are +∞ until a finite J, never 0 or NaN, and no
// file of the study holds a NaN.
class DivergeFirst final : public Tuner {
 public:
  std::string name() const override { return "diverge-first"; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions&, TuneSummary* s) override {
    Trace t;
    for (int i = 0; i < 3 && problem.Run(problem.box().upper, &t); ++i) {
    }
    while (problem.Run(rho0, &t)) {
    }
    s->reason = StopReason::kBudget;
  }
};

TEST(GradingTest, DivergingExperimentsGiveInfiniteGapsAndNoNaNAnywhere) {
  Tuners().Add<NoOptions>("test-diverge-first", "diverges first (tests only)", "test-diverge-first",
                            [](const NoOptions&) -> std::unique_ptr<Tuner> { return std::make_unique<DivergeFirst>(); });
  const fs::path dir = TempDir("diverge");
  Config config;
  config.compare.tuners = {"test-diverge-first", "random"};
  config.compare.repetitions = 2;
  config.compare.budget = 6;
  CompareOptions o = Quiet(dir);
  o.problems = {"swinging-link", "swinging-link-noise-high"};
  o.instances = {3};
  const CompareResult r = RunCompareStudy(config, o);
  const CompareRun& run = FindRun(r, "swinging-link-noise-high", 3, "test-diverge-first", 0);
  const StudySetup& s = *r.instances[run.instance].setup;
  ASSERT_FALSE(std::isfinite(s.CleanJ(s.gains.box.upper))) << "the corner should diverge";
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(r.Gap(run, run.best_clean[static_cast<std::size_t>(e)]), kInf) << e;
    EXPECT_EQ(r.Gap(run, run.recommended_clean[static_cast<std::size_t>(e)]), kInf) << e;
  }
  EXPECT_TRUE(std::isfinite(r.Gap(run, run.recommended_clean.back())));
  WriteCompareResults(r, config, o);
  for (const auto& f : fs::recursive_directory_iterator(o.out_dir)) {
    if (!f.is_regular_file()) continue;
    std::ifstream in(f.path());
    std::stringstream text;
    text << in.rdbuf();
    std::string lower = text.str();
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    EXPECT_EQ(lower.find("nan"), std::string::npos) << f.path();
  }
  fs::remove_all(dir);
}

// (At experiment B the recommendation is the one formed from B experiments: benchmark_test's
// CompareTest.RecommendationsAreGradedNoiseFreeWhereverTheyAre.)

// Every tuner table of the user's config reaches suite instances: per tuner family, one
// non-default option changes the run in suite mode.
TEST(GradingTest, EveryTunerTableReachesSuiteInstances) {
  const fs::path dir = TempDir("suite-options");
  struct Case {
    std::string tuner;
    std::function<void(Config&)> change;
  };
  const std::vector<Case> cases = {
      {"ift", [](Config& c) { c.tuner.options.Table<IftTuner::Options>("ift").step_a = 3.0; }},
      {"nlopt-ln_bobyqa", [](Config& c) { c.tuner.options.Table<NloptTuner::Options>("nlopt").initial_step = 0.4; }},
      {"ceres-lm", [](Config& c) { c.tuner.options.Table<CeresTuner::Options>("ceres").relative_step = 1e-3; }},
      {"spsa", [](Config& c) { c.tuner.options.Table<SpsaTuner::Options>("spsa").c = 0.3; }},
      {"random", [](Config& c) { c.tuner.options.Table<RandomSearchTuner::Options>("random").include_initial = !c.tuner.options.Table<RandomSearchTuner::Options>("random").include_initial; }},
      {"pagmo-cmaes", [](Config& c) { c.tuner.options.Table<PagmoTuner::Options>("pagmo").sigma0 = 0.05; }},
      {"bo", [](Config& c) { c.tuner.options.Table<BoTuner::Options>("bo").initial_points = 3; }},
  };
  for (const Case& k : cases) {
    Config base;
    base.compare.tuners = {k.tuner};
    base.compare.repetitions = 1;
    base.compare.budget = 8;
    Config changed = base;
    k.change(changed);
    CompareOptions o = Quiet(dir);
    o.problems = {"paper"};
    o.instances = {2};
    const CompareResult a = RunCompareStudy(base, o), b = RunCompareStudy(changed, o);
    EXPECT_NE(a.runs[0].recommended_clean, b.runs[0].recommended_clean) << k.tuner << ": the option did not reach the instance";
  }
  fs::remove_all(dir);
}

// ------------------------------------------------------------------------ the suite

// Issue 20 item 6: over instances 1–15, every coordinate of ρ* lies at least 5 % of the box's
// log-width from both bounds in at least 80 % of the instances, for every problem.
TEST(SuiteInstancesTest, OptimaAreInteriorInEveryProblem) {
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.base != p.name) continue;
    // Instances 1–15 are shipped for the two-link problems, 1–5 (the default suite's) for the
    // serial arms, whose campaigns cost ~40× more per experiment.
    std::vector<int> interior(static_cast<std::size_t>(p.dimension), 0);
    int shipped = 0;
    for (int i = 1; i <= 15; ++i) {
      const InstanceReference* r = ShippedReference(p.name, i);
      if (r == nullptr) continue;
      ++shipped;
      const StudySetup s = BuildSetup(InstanceConfig(p, i));
      const std::vector<double> pos = r->Positions(s.gains.box);
      for (std::size_t k = 0; k < pos.size(); ++k) interior[k] += (pos[k] >= 0.05 && pos[k] <= 0.95) ? 1 : 0;
    }
    if (shipped == 0) {
      std::cout << p.name << ": no shipped reference; graded on a local campaign (not checked here)\n";
      continue;
    }
    EXPECT_GE(shipped, 5) << p.name;
    // A problem whose optimum reaches a bound in many instances says so (optimum_on_bound, in
    // its description): it tests bound handling too, and needs only half its instances interior
    // (docs/tuners.md#interior-optima); the others need 80 %.
    const int percent = p.optimum_on_bound ? 50 : 80;
    for (std::size_t k = 0; k < interior.size(); ++k) {
      EXPECT_GE(100 * interior[k], percent * shipped)
          << p.name << " gain " << k << " is interior in " << interior[k] << " of " << shipped;
    }
  }
}

// Issue 20 item 5: one σ per noisy problem, in rad and rad/s, the same for every instance: the
// chosen fraction of RMS(y) of instance 1 at its ρ0, to two digits.
TEST(SuiteInstancesTest, NoiseLevelsAreFixedPerProblemInPhysicalUnits) {
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.noise_fraction == 0) continue;
    const Config one = InstanceConfig(FindProblem(p.base), 1);
    const Trace t = BuildSetup(one).RunClean();
    const double rms = std::sqrt(t.y.squaredNorm() / static_cast<double>(t.y.size()));
    std::cout << p.name << ": RMS(y) at instance 1's ρ0 = " << rms << ", σ = " << p.noise_sigma << "\n";
    EXPECT_NEAR(p.noise_sigma, p.noise_fraction * rms, 0.05 * p.noise_fraction * rms) << p.name;
    for (int i = 1; i <= 3; ++i) {
      const Config c = InstanceConfig(p, i);
      EXPECT_EQ(c.noise.sigma_y, p.noise_sigma);
      EXPECT_EQ(c.noise.sigma_ydot, p.noise_sigma);
    }
  }
}

// Issue 20 item 7: instances 1–5 of every problem are frozen. Their full effective values hash
// (noise included), J at ρ0 and the reference's J_ref and J* are pinned in
// tests/golden/suite_instances.json; any change to what an instance is fails here and needs a
// new suite version (and reference). The shipped reference agrees with the instance keys.
TEST(SuiteInstancesTest, InstancesOneToFiveAreFrozen) {
  std::ifstream in(golden::SourceDir() / "tests" / "golden" / "suite_instances.json");
  ASSERT_TRUE(in) << "tests/golden/suite_instances.json";
  const nlohmann::json pinned = nlohmann::json::parse(in);
  int checked = 0;
  for (const auto& e : pinned.at("instances")) {
    const BenchmarkProblem& p = FindProblem(e.at("problem").get<std::string>());
    const int i = e.at("instance").get<int>();
    const Config c = InstanceConfig(p, i);
    const std::string what = fmt::format("{} instance {}", p.name, i);
    EXPECT_EQ(fmt::format("{:016x}", Fnv1a64(CanonicalValues(c))), e.at("values_hash").get<std::string>()) << what;
    EXPECT_EQ(InstanceKey(c), e.at("instance_key").get<std::string>()) << what;
    const StudySetup s = BuildSetup(c);
    golden::ExpectRel(s.CleanJ(s.gains.initial), e.at("J_rho0").get<double>(), 1e-12, what + " J(ρ0)");
    ++checked;
    if (kShippedWithoutReference.count(p.base)) continue;  // graded on a local campaign
    const InstanceReference* r = ShippedReference(p.base, i);
    ASSERT_NE(r, nullptr) << what;
    EXPECT_EQ(r->key, InstanceKey(c)) << what;
    EXPECT_EQ(r->J_ref, e.at("J_ref").get<double>()) << what;
    EXPECT_EQ(r->J_star, e.at("J_star").get<double>()) << what;
    if (p.base == p.name) {  // the design's median from scratch (64 experiments)
      EXPECT_EQ(ReferenceLevel(s, 2), r->J_design) << what;
    }
  }
  EXPECT_EQ(checked, 5 * static_cast<int>(BenchmarkProblems().size()));
}

// Generates tests/golden/suite_instances.json (run on purpose, then review the diff).
TEST(SuiteInstancesTest, DISABLED_PrintFrozenInstances) {
  nlohmann::json list = nlohmann::json::array();
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    for (int i = 1; i <= 5; ++i) {
      const Config c = InstanceConfig(p, i);
      const StudySetup s = BuildSetup(c);
      const InstanceReference* r = ShippedReference(p.base, i);
      list.push_back({{"problem", p.name}, {"instance", i},
                      {"values_hash", fmt::format("{:016x}", Fnv1a64(CanonicalValues(c)))},
                      {"instance_key", InstanceKey(c)}, {"J_rho0", s.CleanJ(s.gains.initial)},
                      {"J_ref", r ? r->J_ref : 0.0}, {"J_star", r ? r->J_star : 0.0}});
    }
  }
  std::cout << nlohmann::json{{"about", "Frozen suite instances (issue 20): GradingTest reads these. "
                                        "Regenerate with --gtest_also_run_disabled_tests "
                                        "--gtest_filter=*PrintFrozenInstances only with a new suite version."},
                              {"instances", list}}.dump(1)
            << "\n";
}

}  // namespace
}  // namespace tunebench
