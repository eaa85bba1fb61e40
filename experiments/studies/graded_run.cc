#include "experiments/studies/graded_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lib/core/random.h"
#include "lib/sim/cost.h"

namespace tunebench {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs the tuner's experiments and, beside each, what the grading needs: the noise-free trace
// (a second, uncharged experiment when the problem is noisy) for J and for what the plant
// suffered. Results are kept by experiment index, so batches may run it from several threads
// (Problem::RunBatch): each call uses the shared shadow trace when it is free, else its own.
class GradingRunner final : public ExperimentRunner {
 public:
  GradingRunner(std::shared_ptr<const ExperimentRunner> measured,
                std::shared_ptr<const ExperimentRunner> clean, double lambda)
      : measured_(std::move(measured)), clean_(std::move(clean)), lambda_(lambda) {}
  int num_samples() const override { return measured_->num_samples(); }
  int num_outputs() const override { return measured_->num_outputs(); }
  double sample_time() const override { return measured_->sample_time(); }
  bool noisy() const override { return measured_->noisy(); }
  double output_noise_sigma() const override { return measured_->output_noise_sigma(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    const auto start = std::chrono::steady_clock::now();
    measured_->Run(input, trace);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!measured_->noisy()) {
      Account(input, *trace, seconds);
      return;
    }
    std::unique_lock<std::mutex> shadow_lock(shadow_mutex_, std::try_to_lock);
    Trace local;
    Trace* clean = shadow_lock.owns_lock() ? &shadow_ : &local;
    clean_->Run(input, clean);
    Account(input, *clean, seconds);
  }
  // The noise-free J of experiment `index` (+∞ when it failed or had a reference injected).
  double clean_J(int index) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto i = static_cast<std::size_t>(index);
    return i < clean_J_.size() ? clean_J_[i] : kInf;
  }
  double seconds() const { return seconds_; }
  int diverged() const { return diverged_; }
  double peak_error() const { return peak_error_; }
  double peak_torque() const { return peak_torque_; }

 private:
  void Account(const ExperimentInput& input, const Trace& clean, double seconds) const {
    const int n = clean.num_recorded;
    const double J = input.reference == nullptr && clean.status.ok() ? ComputeCost(clean, lambda_) : kInf;
    const double error = n > 0 ? clean.y.topRows(n).cwiseAbs().maxCoeff() : 0.0;
    const double torque = n > 0 ? clean.tau.topRows(n).cwiseAbs().maxCoeff() : 0.0;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto i = static_cast<std::size_t>(input.experiment_index);
    if (clean_J_.size() <= i) clean_J_.resize(i + 1, kInf);
    clean_J_[i] = J;
    seconds_ += seconds;
    if (!clean.status.ok()) ++diverged_;
    peak_error_ = std::max(peak_error_, error);
    peak_torque_ = std::max(peak_torque_, torque);
  }

  std::shared_ptr<const ExperimentRunner> measured_, clean_;
  double lambda_;
  mutable std::mutex shadow_mutex_, mutex_;
  mutable Trace shadow_;
  mutable std::vector<double> clean_J_;  // by experiment index (≤ the budget)
  mutable double seconds_ = 0, peak_error_ = 0, peak_torque_ = 0;
  mutable int diverged_ = 0;
};

// After every experiment e: the noise-free J of the recommendation formed from experiments
// 1 … e — the point the tuner would hand over (Problem::Recommend: IFT's iterate, CMA-ES's mean,
// BO's posterior-mean minimiser, ...), or its best measured point while it never recommends
// (Nevergrad's grading) — and the best noise-free J of the evaluated points (the oracle view).
// A tuner recommends after an experiment, before the next one, so entry e is settled when
// experiment e + 1 arrives (or at Finish): at gains an un-injected experiment of the run has
// used (that one included; Ceres's and IFT's iterates mostly are), by that experiment's
// noise-free J — the clean simulation is deterministic, so these are the bits a new run would
// give; otherwise by one uncounted noise-free run, remembered too.
class Recorder final : public ExperimentObserver {
 public:
  Recorder(const GradingRunner& runner, const StudySetup& setup) : runner_(runner), setup_(setup) {}
  void OnExperiment(const ExperimentRecord& r) override {
    const double clean = runner_.clean_J(r.index);
    if (!r.injected) graded_.emplace(Key(r.rho), clean);
    Settle();
    if (clean < best_clean_) {
      best_clean_ = clean;
      best_rho = r.rho;
    }
    if (!r.injected && r.ok && r.J == r.best_J && r.J < best_measured_) {
      best_measured_ = r.J;
      best_measured_clean_ = clean;
      best_measured_rho_ = r.rho;
    }
    best.push_back(best_clean_);
    recommended.push_back(best_measured_clean_);  // provisional: settled by the next event
    rows.push_back({r.rho, r.ok ? r.J : kInf, clean, r.ok, r.injected});
    open_ = true;
  }
  void OnRecommendation(const GainVector& rho) override {
    explicit_ = true;
    recommendation_ = rho;
  }
  // Settles the last entry (a recommendation made after the last experiment counts for it).
  void Finish() { Settle(); }
  // The recommendation at the end: the tuner's, or its best measured point.
  GainVector final_recommendation() const { return explicit_ ? recommendation_ : best_measured_rho_; }
  std::vector<double> best, recommended;
  std::vector<ExperimentRow> rows;
  GainVector best_rho;

 private:
  void Settle() {
    if (!open_) return;
    open_ = false;
    if (explicit_) recommended.back() = Grade(recommendation_);
  }
  // The gains' bits: equal keys, equal inputs to the deterministic clean simulation.
  static std::string Key(const GainVector& rho) {
    return std::string(reinterpret_cast<const char*>(rho.data()),
                       static_cast<std::size_t>(rho.size()) * sizeof(double));
  }
  double Grade(const GainVector& rho) {
    const auto [it, inserted] = graded_.try_emplace(Key(rho), 0.0);
    if (inserted) it->second = setup_.CleanJ(rho);
    return it->second;
  }

  const GradingRunner& runner_;
  const StudySetup& setup_;
  // Noise-free J by gains, of the run's experiments and graded recommendations (≤ budget +
  // recommendations entries).
  std::unordered_map<std::string, double> graded_;
  double best_clean_ = kInf, best_measured_ = kInf, best_measured_clean_ = kInf;
  GainVector recommendation_, best_measured_rho_;
  bool explicit_ = false, open_ = false;
};

nlohmann::json Numbers(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return a;
}
nlohmann::json Numbers(const GainVector& v) {
  return Numbers(std::vector<double>(v.data(), v.data() + v.size()));
}

// A JSON number or null (+∞) that is finite-or-∞ and >= 0: a J, a time, a peak.
double NonNegative(const nlohmann::json& x, const std::string& what, bool allow_inf) {
  if (x.is_null() && allow_inf) return kInf;
  if (!x.is_number()) throw std::runtime_error(fmt::format("{} is {}: expected a number", what, x.dump().substr(0, 80)));
  const double v = x.get<double>();
  if (!(v >= 0) || !std::isfinite(v)) throw std::runtime_error(fmt::format("{} = {}: expected a finite number >= 0", what, v));
  return v;
}

std::vector<double> Curve(const nlohmann::json& j, const char* key, std::size_t max) {
  const nlohmann::json& a = j.at(key);
  if (!a.is_array() || a.size() > max) {
    throw std::runtime_error(fmt::format("'{}' is not an array of at most {} values", key, max));
  }
  std::vector<double> v;
  v.reserve(a.size());
  for (std::size_t e = 0; e < a.size(); ++e) v.push_back(NonNegative(a[e], fmt::format("{}[{}]", key, e), true));
  return v;
}

GainVector Gains(const nlohmann::json& a, const std::string& what, const GainBox& box) {
  if (!a.is_array() || static_cast<int>(a.size()) != box.size()) {
    throw std::runtime_error(fmt::format("'{}' does not hold {} gains", what, box.size()));
  }
  GainVector rho(box.size());
  for (int i = 0; i < box.size(); ++i) {
    const nlohmann::json& x = a[static_cast<std::size_t>(i)];
    if (!x.is_number()) throw std::runtime_error(fmt::format("{}[{}] is not a number", what, i));
    rho[i] = x.get<double>();
  }
  if (!rho.allFinite() || !box.Contains(rho)) {
    throw std::runtime_error(fmt::format("'{}' = [{}] lies outside the gain box", what,
                                         fmt::join(rho.data(), rho.data() + rho.size(), ", ")));
  }
  return rho;
}

int Count(const nlohmann::json& j, const char* key, int lo, int hi) {
  const nlohmann::json& x = j.at(key);
  if (!x.is_number_integer() || x.get<long long>() < lo || x.get<long long>() > hi) {
    throw std::runtime_error(fmt::format("'{}' = {}: expected an integer in [{}, {}]", key, x.dump().substr(0, 80), lo, hi));
  }
  return x.get<int>();
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool SameBits(const GainVector& a, const GainVector& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

// Rows against the curves: the oracle's curve is the running minimum of the rows' clean J.
std::vector<ExperimentRow> ReadRows(const nlohmann::json& a, const CompareRun& run, const GainBox& box) {
  if (!a.is_array() || static_cast<int>(a.size()) != run.experiments) {
    throw std::runtime_error(fmt::format("'rows' does not hold one row per experiment ({})", run.experiments));
  }
  std::vector<ExperimentRow> rows;
  rows.reserve(a.size());
  double best = kInf;
  for (std::size_t e = 0; e < a.size(); ++e) {
    const nlohmann::json& r = a[e];
    const std::string where = fmt::format("rows[{}]", e);
    if (!r.is_array() || r.size() != 5 || !r[3].is_boolean() || !r[4].is_boolean()) {
      throw std::runtime_error(where + " is not [gains, J, J_clean, ok, injected]");
    }
    ExperimentRow row;
    row.rho = Gains(r[0], where + ".gains", box);
    if (r[1].is_null()) {
      row.J = kInf;
    } else if (r[1].is_number() && std::isfinite(r[1].get<double>())) {
      row.J = r[1].get<double>();
      if (row.J < 0) throw std::runtime_error(where + ": a negative J (J is a sum of squares)");
    } else {
      throw std::runtime_error(where + ": J is not a number");
    }
    row.J_clean = NonNegative(r[2], where + ".J_clean", true);
    row.ok = r[3].get<bool>();
    row.injected = r[4].get<bool>();
    if (!row.ok && (row.J < kInf || row.J_clean < kInf)) throw std::runtime_error(where + ": a failed experiment with a J");
    if (row.injected && row.J_clean < kInf) throw std::runtime_error(where + ": an injected experiment with a noise-free J");
    best = std::min(best, row.J_clean);
    if (!SameBits(best, run.best_clean[e])) {
      throw std::runtime_error(fmt::format("best_clean[{}] = {} is not the best noise-free J of rows 0…{} ({})", e,
                                           run.best_clean[e], e, best));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

std::uint64_t InstanceSeed(const CompareInstance& inst) {
  if (inst.problem == "config") return 0;
  return StreamSeed(Fnv1a64(inst.problem), static_cast<std::uint64_t>(inst.instance));
}

RunStart DrawRunStart(const CompareInstance& inst, int repetition, std::uint64_t compare_seed) {
  RunStart start;
  start.repetition = repetition;
  start.instance_seed = InstanceSeed(inst);
  Random rng(StreamSeed(compare_seed ^ start.instance_seed, static_cast<std::uint64_t>(repetition)));
  start.rho0 = inst.setup->gains.DrawStart(rng);
  start.J0 = inst.setup->CleanJ(start.rho0);
  return start;
}

struct GradedRun::State {
  State(const CompareInstance& inst, std::size_t index, std::string tuner_name, const RunStart& s)
      : instance(inst),
        instance_index(index),
        tuner(std::move(tuner_name)),
        start(s),
        runner(std::make_shared<GradingRunner>(
            inst.setup->RunnerWithNoiseSeed(StreamSeed(inst.setup->config.noise.seed ^ s.instance_seed,
                                                       static_cast<std::uint64_t>(s.repetition))),
            inst.setup->clean_runner, inst.setup->lambda.value)),
        problem(runner, inst.setup->lambda.value, inst.setup->gains.box, inst.budget()),
        recorder(*runner, *inst.setup) {
    problem.AddObserver(&recorder);
  }
  const CompareInstance& instance;
  std::size_t instance_index;
  std::string tuner;
  RunStart start;
  std::shared_ptr<GradingRunner> runner;
  Problem problem;
  Recorder recorder;
  bool finished = false;
};

GradedRun::GradedRun(const CompareInstance& inst, std::size_t instance_index, std::string tuner,
                     const RunStart& start)
    : state_(std::make_unique<State>(inst, instance_index, std::move(tuner), start)) {}
GradedRun::~GradedRun() = default;

Problem& GradedRun::problem() { return state_->problem; }

std::uint64_t TunerSeed(const CompareInstance& inst, const RunStart& start) {
  return StreamSeed(inst.setup->config.compare.seed ^ 0x5bd1e995ULL ^ start.instance_seed,
                    static_cast<std::uint64_t>(start.repetition));
}

std::uint64_t GradedRun::tuner_seed() const { return TunerSeed(state_->instance, state_->start); }

double GradedRun::measured_J(int index) const {
  const std::vector<ExperimentRow>& rows = state_->recorder.rows;
  return index >= 0 && static_cast<std::size_t>(index) < rows.size() ? rows[static_cast<std::size_t>(index)].J : kInf;
}

CompareRun GradedRun::Finish(std::string reason, std::string message, double wall_seconds) {
  State& s = *state_;
  if (s.finished) throw std::logic_error("GradedRun::Finish called twice");
  s.finished = true;
  s.recorder.Finish();
  CompareRun run;
  run.instance = s.instance_index;
  run.tuner = s.tuner;
  run.repetition = s.start.repetition;
  run.rho0 = s.start.rho0;
  run.J0 = s.start.J0;
  run.reason = std::move(reason);
  run.message = std::move(message);
  run.wall_seconds = wall_seconds;
  run.experiments = s.problem.experiments_used();
  run.experiment_seconds = s.runner->seconds();
  run.best_clean = std::move(s.recorder.best);
  run.recommended_clean = std::move(s.recorder.recommended);
  run.rows = std::move(s.recorder.rows);
  const GainVector final_recommendation = s.recorder.final_recommendation();
  run.recommended = final_recommendation.size() ? final_recommendation : s.start.rho0;
  run.best_rho = s.recorder.best_rho.size() ? s.recorder.best_rho : s.start.rho0;
  run.diverged = s.runner->diverged();
  run.peak_error = s.runner->peak_error();
  run.peak_torque = s.runner->peak_torque();
  return run;
}

nlohmann::json RunToJson(const CompareRun& run, const CompareInstance& inst, bool with_rows) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ExperimentRow& r : run.rows) {
    rows.push_back({Numbers(r.rho), std::isfinite(r.J) ? nlohmann::json(r.J) : nlohmann::json(nullptr),
                    std::isfinite(r.J_clean) ? nlohmann::json(r.J_clean) : nlohmann::json(nullptr), r.ok,
                    r.injected});
  }
  return {{"problem", inst.problem}, {"instance", inst.instance}, {"tuner", run.tuner},
          {"repetition", run.repetition}, {"rho0", Numbers(run.rho0)}, {"J0", run.J0},
          {"best_clean", Numbers(run.best_clean)}, {"recommended_clean", Numbers(run.recommended_clean)},
          {"recommended", Numbers(run.recommended)}, {"best_rho", Numbers(run.best_rho)},
          {"experiments", run.experiments}, {"reason", run.reason}, {"message", run.message},
          {"wall_seconds", run.wall_seconds}, {"experiment_seconds", run.experiment_seconds},
          {"diverged", run.diverged}, {"peak_error", run.peak_error}, {"peak_torque", run.peak_torque},
          {"rows", with_rows ? rows : nlohmann::json(nullptr)}};
}

CompareRun RunFromJson(const nlohmann::json& j, const CompareInstance& inst, std::size_t instance_index,
                       const RunStart& start) {
  if (!j.is_object()) throw std::runtime_error("a run is not a JSON object");
  const GainBox& box = inst.setup->gains.box;
  CompareRun run;
  run.instance = instance_index;
  if (!j.at("problem").is_string() || j.at("problem") != inst.problem || j.at("instance") != inst.instance) {
    throw std::runtime_error(fmt::format("the run is of {} instance {}, expected {} instance {}",
                                         j.at("problem").dump().substr(0, 80), j.at("instance").dump().substr(0, 20),
                                         inst.problem, inst.instance));
  }
  if (!j.at("tuner").is_string() || j.at("tuner").get<std::string>().empty()) throw std::runtime_error("'tuner' is not a name");
  run.tuner = j.at("tuner").get<std::string>();
  run.repetition = Count(j, "repetition", 0, kMaxCompareRepetitions - 1);
  if (run.repetition != start.repetition) throw std::runtime_error("'repetition' is not the expected one");
  run.rho0 = Gains(j.at("rho0"), "rho0", box);
  run.J0 = NonNegative(j.at("J0"), "J0", true);
  if (!SameBits(run.rho0, start.rho0) || !SameBits(run.J0, start.J0)) {
    throw std::runtime_error(fmt::format("its start ρ0 or J(ρ0) is not this study's start of repetition {} (another "
                                         "compare.seed, suite or build)", run.repetition));
  }
  const int budget = inst.budget();
  run.experiments = Count(j, "experiments", 0, budget);
  run.best_clean = Curve(j, "best_clean", static_cast<std::size_t>(budget));
  run.recommended_clean = Curve(j, "recommended_clean", static_cast<std::size_t>(budget));
  if (static_cast<int>(run.best_clean.size()) != run.experiments ||
      run.recommended_clean.size() != run.best_clean.size()) {
    throw std::runtime_error(fmt::format("its curves hold {} and {} values for {} experiments", run.best_clean.size(),
                                         run.recommended_clean.size(), run.experiments));
  }
  for (std::size_t e = 1; e < run.best_clean.size(); ++e) {
    if (run.best_clean[e] > run.best_clean[e - 1]) {
      throw std::runtime_error(fmt::format("best_clean rises at experiment {} (a best-so-far curve never does)", e + 1));
    }
  }
  run.recommended = Gains(j.at("recommended"), "recommended", box);
  run.best_rho = Gains(j.at("best_rho"), "best_rho", box);
  // Tuners' stop reasons (tuners/tuner.h ToString), and "finished" for an outside run.
  const std::vector<std::string> reasons = {"not_run", "iterations", "budget", "step_tolerance", "converged",
                                            "callback", "failure", "finished"};
  if (!j.at("reason").is_string() ||
      std::find(reasons.begin(), reasons.end(), j.at("reason").get<std::string>()) == reasons.end()) {
    throw std::runtime_error(fmt::format("'reason' = {}: expected one of {}", j.at("reason").dump().substr(0, 80),
                                         fmt::join(reasons, ", ")));
  }
  run.reason = j.at("reason").get<std::string>();
  if (!j.at("message").is_string()) throw std::runtime_error("'message' is not a string");
  run.message = j.at("message").get<std::string>().substr(0, 2000);
  run.wall_seconds = NonNegative(j.at("wall_seconds"), "wall_seconds", false);
  run.experiment_seconds = NonNegative(j.at("experiment_seconds"), "experiment_seconds", false);
  run.diverged = Count(j, "diverged", 0, run.experiments);
  run.peak_error = NonNegative(j.at("peak_error"), "peak_error", false);
  run.peak_torque = NonNegative(j.at("peak_torque"), "peak_torque", false);
  if (!j.at("rows").is_null()) run.rows = ReadRows(j.at("rows"), run, box);  // null: not kept (the archive)
  return run;
}

void VerifyRunAgainstSimulation(const CompareRun& run, const CompareInstance& inst) {
  auto check = [&](const char* what, const GainVector& rho, double recorded) {
    if (!(recorded < kInf)) return;  // +∞: nothing was graded at this point
    const double J = inst.setup->CleanJ(rho);
    if (!SameBits(J, recorded)) {
      throw std::runtime_error(fmt::format("its {} J = {:.17g} at [{}] re-simulates to {:.17g} (a forged or stale record)",
                                           what, recorded, fmt::join(rho.data(), rho.data() + rho.size(), ", "), J));
    }
  };
  if (!run.recommended_clean.empty()) check("final recommendation's", run.recommended, run.recommended_clean.back());
  if (!run.best_clean.empty()) check("best point's", run.best_rho, run.best_clean.back());
}

}  // namespace tunebench
