#include "tuners/bo/bo_tuner.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <nlopt.hpp>

#include "tuners/batch.h"

namespace tunebench {
namespace {

constexpr std::uint64_t kBoStream = 0x4241'594f;  // "BAYO": not shared with other tuners
constexpr int kDesignTries = 20;                  // hypercubes compared by maximin distance
constexpr std::size_t kSolveBlock = 64;  // candidates solved for their exact variance at a time
constexpr int kPolishEvaluations = 100;           // LBFGS evaluations per acquisition start
constexpr double kPerturbationScales[] = {0.1, 0.01, 0.001};  // around the incumbent (u units)
constexpr double kVeryLow = -1e100;  // the acquisition where it is exactly 0 (log EI = −∞)
constexpr double kTinyJ = 1e-300;    // log J of J = 0
// The hyper-parameter schedule (Fit): up to kFitEvery observations, a fit with random starts at
// every one; beyond, a fit when the data have grown by kRefitGrowthPercent since the last fit, with
// random starts when they have grown by kRestartGrowthPercent since the last random starts.
// Growths as percentages, compared in integers (1.1 · 50 is not 55 in floating point).
constexpr int kFitEvery = 50;
constexpr int kRefitGrowthPercent = 110;
constexpr int kRestartGrowthPercent = 150;

// log h(z) with h(z) = φ(z) + z Φ(z) (EI = σ h(z)), and the ratios Φ/h and φ/h for the
// gradient; the Mills-ratio series below z = −10, where both terms of h cancel.
void LogEiTerms(double z, double* log_h, double* Phi_over_h, double* phi_over_h) {
  const double log_phi = -0.5 * z * z - 0.5 * std::log(2.0 * std::numbers::pi);
  if (z > -10.0) {
    const double phi = std::exp(log_phi);
    const double Phi = 0.5 * std::erfc(-z / std::numbers::sqrt2);
    const double h = phi + z * Phi;
    *log_h = std::log(h);
    *Phi_over_h = Phi / h;
    *phi_over_h = phi / h;
    return;
  }
  const double z2 = z * z;
  const double series = 1.0 / z2 - 3.0 / (z2 * z2) + 15.0 / (z2 * z2 * z2);  // h/φ
  *log_h = log_phi + std::log(series);
  *phi_over_h = 1.0 / series;
  *Phi_over_h = (1.0 / -z) * (1.0 - 1.0 / z2 + 3.0 / (z2 * z2)) / series;  // (Φ/φ)(φ/h)
}

struct PolishObjective {
  const BayesianOptimizer* bo = nullptr;
  int dim = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_u;

  double operator()(const double* x, double* grad) {
    const Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(x, dim);
    Eigen::VectorXd g;
    const double a = bo->Acquisition(u, grad != nullptr ? &g : nullptr);
    if (grad != nullptr) {
      for (int i = 0; i < dim; ++i) grad[i] = std::isfinite(g[i]) ? -g[i] : 0.0;
    }
    if (a > best_value) {
      best_value = a;
      best_u = u;
    }
    return -a;
  }
};

double PolishThunk(unsigned /*n*/, const double* x, double* grad, void* data) {
  return (*static_cast<PolishObjective*>(data))(x, grad);
}

GaussianProcess::Options GpOptions(const BoTuner::Options& o, bool noisy) {
  GaussianProcess::Options g;
  g.standardize = true;
  g.center = GaussianProcess::Center::kMax;  // pessimistic prior mean (see bo_tuner.h)
  g.learn_noise = noisy;
  g.noise_variance = noisy ? o.noise_floor : o.noiseless_variance;
  g.fit_starts = o.hyper_starts;
  return g;
}

}  // namespace

bool BoTuner::Options::IsValid(std::string* error) const {
  auto bad = [error](const char* key, const std::string& value, const std::string& expected) {
    *error = fmt::format("tuner.bo.{} = {} is invalid: expected {}", key, value, expected);
    return false;
  };
  // Upper limits: the design, the candidates and the fits' starts drive memory and time
  // (a Gaussian process of m points costs m² memory and m³ time), whatever the budget.
  if (initial_points < 0 || initial_points > kMaxInitialPoints) {
    return bad("initial_points", std::to_string(initial_points),
               fmt::format("an integer in [1, {}], or 0 for max(2n + 1, 5)", kMaxInitialPoints));
  }
  if (!(std::isfinite(xi) && xi >= 0)) {
    return bad("xi", fmt::format("{}", xi), "a finite number >= 0");
  }
  if (!(std::isfinite(kappa) && kappa >= 0)) {
    return bad("kappa", fmt::format("{}", kappa), "a finite number >= 0");
  }
  if (candidates < 1 || candidates > kMaxCandidates) {
    return bad("candidates", std::to_string(candidates),
               fmt::format("an integer in [1, {}]", kMaxCandidates));
  }
  if (acquisition_starts < 0 || acquisition_starts > kMaxAcquisitionStarts) {
    return bad("acquisition_starts", std::to_string(acquisition_starts),
               fmt::format("an integer in [0, {}]", kMaxAcquisitionStarts));
  }
  if (hyper_starts < 0 || hyper_starts > kMaxHyperStarts) {
    return bad("hyper_starts", std::to_string(hyper_starts),
               fmt::format("an integer in [0, {}]", kMaxHyperStarts));
  }
  if (!(std::isfinite(noise_floor) && noise_floor > 0 && noise_floor < 1)) {
    return bad("noise_floor", fmt::format("{}", noise_floor), "a number in (0, 1)");
  }
  if (!(std::isfinite(noiseless_variance) && noiseless_variance > 0 && noiseless_variance < 1)) {
    return bad("noiseless_variance", fmt::format("{}", noiseless_variance), "a number in (0, 1)");
  }
  if (!(std::isfinite(crash_margin) && crash_margin >= 0)) {
    return bad("crash_margin", fmt::format("{}", crash_margin), "a finite number >= 0");
  }
  return true;
}

BoTuner::BoTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

// ---------------------------------------------------------------------------------------------
// BayesianOptimizer

BayesianOptimizer::BayesianOptimizer(const BoTuner::Options& options, int dim, bool noisy,
                                     std::uint64_t seed)
    : options_(options), dim_(dim), noisy_(noisy), rng_(seed), gp_(dim, GpOptions(options, noisy)) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

void BayesianOptimizer::Add(const Eigen::VectorXd& u, double J) {
  if (u.size() != dim_ || !u.allFinite()) {
    throw std::invalid_argument("BayesianOptimizer::Add: u must be a finite point of the cube");
  }
  U_.push_back(u);
  J_.push_back(std::isnan(J) ? std::numeric_limits<double>::infinity() : J);
}

std::vector<Eigen::VectorXd> BayesianOptimizer::InitialDesign(const Eigen::VectorXd& u0,
                                                               int points) {
  std::vector<Eigen::VectorXd> design = {u0};
  const int m = points - 1;
  if (m <= 0) return design;
  std::vector<Eigen::VectorXd> best;
  double best_score = -1.0;
  std::vector<int> perm(static_cast<std::size_t>(m));
  for (int t = 0; t < kDesignTries; ++t) {
    std::vector<Eigen::VectorXd> lhs(static_cast<std::size_t>(m), Eigen::VectorXd(dim_));
    for (int j = 0; j < dim_; ++j) {
      std::iota(perm.begin(), perm.end(), 0);
      for (int i = m - 1; i > 0; --i) {  // Fisher–Yates
        const int k = std::min(i, static_cast<int>(rng_.Uniform() * (i + 1)));
        std::swap(perm[static_cast<std::size_t>(i)], perm[static_cast<std::size_t>(k)]);
      }
      for (int i = 0; i < m; ++i) {
        const auto k = static_cast<std::size_t>(i);
        lhs[k][j] = (perm[k] + rng_.Uniform()) / m;
      }
    }
    double score = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < lhs.size(); ++a) {
      score = std::min(score, (lhs[a] - u0).norm());
      for (std::size_t b = a + 1; b < lhs.size(); ++b) {
        score = std::min(score, (lhs[a] - lhs[b]).norm());
      }
    }
    if (score > best_score) {
      best_score = score;
      best = std::move(lhs);
    }
  }
  design.insert(design.end(), best.begin(), best.end());
  return design;
}

Eigen::VectorXd BayesianOptimizer::Targets() const {
  const int n = size();
  Eigen::VectorXd y(n);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int i = 0; i < n; ++i) {
    const double J = J_[static_cast<std::size_t>(i)];
    if (!std::isfinite(J)) continue;
    y[i] = options_.log_cost ? std::log(std::max(J, kTinyJ)) : J;
    lo = std::min(lo, y[i]);
    hi = std::max(hi, y[i]);
  }
  const double range = hi > lo ? hi - lo : 1.0;
  const double crash = hi + options_.crash_margin * range;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(J_[static_cast<std::size_t>(i)])) y[i] = crash;
  }
  return y;
}

void BayesianOptimizer::Fit() {
  if (fitted_size_ == size()) return;
  const int n = size();
  Eigen::MatrixXd U(dim_, n);
  for (int i = 0; i < n; ++i) U.col(i) = U_[static_cast<std::size_t>(i)];
  const Eigen::VectorXd y = Targets();
  gp_.SetData(U, y);  // factorises K at the current θ
  // Each likelihood evaluation costs O(n³) (K⁻¹ for the gradient), and a fit takes 10–60 of
  // them: refitting at every observation made a proposal at n = 300 cost about 0.1–1 s, and the
  // whole run O(n⁴). While the data are few the likelihood is multimodal and moves with every
  // point, so fit every time, with random starts; beyond kFitEvery, θ changes slowly, so fit
  // when the data have grown by 10 % (warm start) or 50 % (random starts too), and keep θ in
  // between — O(n³ log n) for the run. Random starts draw from rng_; warm starts draw nothing.
  const bool early = n <= kFitEvery;
  const bool restarts = early || 100 * n >= kRestartGrowthPercent * last_restart_size_;
  if (restarts || 100 * n >= kRefitGrowthPercent * last_fit_size_) {
    gp_.FitHyperparameters(rng_, restarts ? options_.hyper_starts : 0);
    last_fit_size_ = n;
    if (restarts) last_restart_size_ = n;
    ++hyperparameter_fits_;
  }
  fitted_size_ = n;
  incumbent_ = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(J_[static_cast<std::size_t>(i)])) continue;
    if (noisy_) {
      double mean = 0.0;
      gp_.Predict(U.col(i), &mean, nullptr);
      incumbent_ = std::min(incumbent_, mean);
    } else {
      incumbent_ = std::min(incumbent_, y[i]);
    }
  }
}

int BayesianOptimizer::BestPosteriorIndex() {
  int best = -1;
  double best_mean = std::numeric_limits<double>::infinity();
  bool any = false;
  for (double J : J_) any = any || std::isfinite(J);
  if (!any) return -1;
  Fit();
  for (int i = 0; i < size(); ++i) {
    if (!std::isfinite(J_[static_cast<std::size_t>(i)])) continue;
    double mean = 0.0;
    gp_.Predict(U_[static_cast<std::size_t>(i)], &mean, nullptr);
    if (mean < best_mean) {
      best_mean = mean;
      best = i;
    }
  }
  return best;
}

namespace {

struct MeanObjective {
  const GaussianProcess* gp = nullptr;
  int dim = 0;
  double best_value = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_u;

  double operator()(const double* x, double* grad) {
    const Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(x, dim);
    double mean = 0.0;
    Eigen::VectorXd g;
    gp->Predict(u, &mean, nullptr, grad != nullptr ? &g : nullptr);
    if (grad != nullptr) {
      for (int i = 0; i < dim; ++i) grad[i] = std::isfinite(g[i]) ? g[i] : 0.0;
    }
    if (mean < best_value) {
      best_value = mean;
      best_u = u;
    }
    return mean;
  }
};

double MeanThunk(unsigned /*n*/, const double* x, double* grad, void* data) {
  return (*static_cast<MeanObjective*>(data))(x, grad);
}

// Minimises `objective` (an NLopt callback on `data`) by L-BFGS in the unit box from each start in
// turn, at most kPolishEvaluations evaluations each. The objective keeps the best point it has
// seen, so a roundoff-limited stop or a failed line search loses nothing.
void PolishInUnitBox(int dim, nlopt::func objective, void* data,
                     const std::vector<const Eigen::VectorXd*>& starts) {
  if (starts.empty()) return;
  nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(dim));
  opt.set_lower_bounds(std::vector<double>(static_cast<std::size_t>(dim), 0.0));
  opt.set_upper_bounds(std::vector<double>(static_cast<std::size_t>(dim), 1.0));
  opt.set_min_objective(objective, data);
  opt.set_maxeval(kPolishEvaluations);
  opt.set_ftol_rel(1e-12);
  opt.set_xtol_rel(1e-10);
  for (const Eigen::VectorXd* start : starts) {
    std::vector<double> x(start->data(), start->data() + dim);
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // Roundoff-limited or a failed line search: the best point seen is kept.
    }
  }
}

}  // namespace

Eigen::VectorXd BayesianOptimizer::MinimizePosteriorMean() {
  std::vector<std::pair<double, int>> starts;
  for (int i = 0; i < size(); ++i) {
    if (!std::isfinite(J_[static_cast<std::size_t>(i)])) continue;
    starts.push_back({0.0, i});
  }
  if (starts.empty()) return Eigen::VectorXd();
  Fit();
  for (auto& [mean, i] : starts) gp_.Predict(U_[static_cast<std::size_t>(i)], &mean, nullptr);
  std::stable_sort(starts.begin(), starts.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  MeanObjective objective;
  objective.gp = &gp_;
  objective.dim = dim_;
  objective.best_value = starts[0].first;
  objective.best_u = U_[static_cast<std::size_t>(starts[0].second)];
  std::vector<const Eigen::VectorXd*> polish_starts;
  for (std::size_t s = 0; s < std::min<std::size_t>(3, starts.size()); ++s) {
    polish_starts.push_back(&U_[static_cast<std::size_t>(starts[s].second)]);
  }
  PolishInUnitBox(dim_, MeanThunk, &objective, polish_starts);
  return objective.best_u.cwiseMax(0.0).cwiseMin(1.0);
}

double BayesianOptimizer::Acquisition(const Eigen::VectorXd& u, Eigen::VectorXd* gradient) const {
  double mu = 0.0, var = 0.0;
  Eigen::VectorXd dmu, dvar;
  gp_.Predict(u, &mu, &var, gradient != nullptr ? &dmu : nullptr,
              gradient != nullptr ? &dvar : nullptr);
  return AcquisitionValue(mu, var, gradient != nullptr ? &dmu : nullptr, &dvar, gradient);
}

double BayesianOptimizer::AcquisitionValue(double mu, double var, const Eigen::VectorXd* dmu,
                                           const Eigen::VectorXd* dvar,
                                           Eigen::VectorXd* gradient) const {
  const double scale = gp_.output_scale();
  const double sd = std::sqrt(var);
  const bool has_sd = sd > 1e-12 * scale;
  const bool grad = gradient != nullptr && dmu != nullptr;
  if (options_.acquisition == BoTuner::Acquisition::kLowerConfidenceBound) {
    if (grad) {
      *gradient = -*dmu;
      if (has_sd) *gradient += options_.kappa * *dvar / (2.0 * sd);
    }
    return -(mu - options_.kappa * sd);
  }
  // log EI, EI = E[max(y* − ξ s_y − f, 0)].
  const double improvement = incumbent_ - options_.xi * scale - mu;
  if (!has_sd) {
    if (improvement > 0) {
      if (grad) *gradient = -*dmu / improvement;
      return std::log(improvement);
    }
    if (grad) gradient->setZero(dim_);
    return kVeryLow;
  }
  const double z = improvement / sd;
  double log_h = 0.0, Phi_over_h = 0.0, phi_over_h = 0.0;
  LogEiTerms(z, &log_h, &Phi_over_h, &phi_over_h);
  if (!std::isfinite(log_h)) {
    if (grad) gradient->setZero(dim_);
    return kVeryLow;
  }
  if (grad) {
    // d log EI = (−Φ dμ + φ dσ) / (σ h),  dσ = dvar / (2σ).
    *gradient = (-Phi_over_h * *dmu + phi_over_h * *dvar / (2.0 * sd)) / sd;
  }
  return std::log(sd) + log_h;
}

// The acquisition on a set of candidates, computed where it can matter. A candidate's mean and
// variance bound (PredictBatch) bound its acquisition from above (EI and −LCB both grow with
// the variance); the exact variances, O(n²) each, are computed in bound order until no unsolved
// candidate can be among the `needed` best — the polish starts and the incumbent of the polish
// come out as if every candidate had been solved. Most are never solved once the data are many.
struct BayesianOptimizer::CandidateSet {
  CandidateSet(const BayesianOptimizer& bo, std::vector<Eigen::VectorXd> candidates)
      : bo(bo), points(std::move(candidates)), count(points.size()) {
    Eigen::MatrixXd C(bo.dim_, static_cast<Eigen::Index>(count));
    for (std::size_t c = 0; c < count; ++c) C.col(static_cast<Eigen::Index>(c)) = points[c];
    Eigen::VectorXd means, bounds;
    bo.gp_.PredictBatch(C, &means, nullptr, &bounds);
    bound.resize(count);
    for (std::size_t c = 0; c < count; ++c) {
      const auto i = static_cast<Eigen::Index>(c);
      bound[c] = bo.AcquisitionValue(means[i], bounds[i], nullptr, nullptr, nullptr);
    }
    by_bound.resize(count);
    std::iota(by_bound.begin(), by_bound.end(), std::size_t{0});
    std::stable_sort(by_bound.begin(), by_bound.end(),
                     [&](std::size_t a, std::size_t b) { return bound[a] > bound[b]; });
    value.assign(count, kVeryLow);
    solved.assign(count, 0);
  }

  // The exact acquisition of the next `how_many` candidates in bound order.
  void Solve(std::size_t how_many) {
    const std::size_t end = std::min(count, next_unsolved + how_many);
    Eigen::MatrixXd S(bo.dim_, static_cast<Eigen::Index>(end - next_unsolved));
    for (std::size_t k = next_unsolved; k < end; ++k) {
      S.col(static_cast<Eigen::Index>(k - next_unsolved)) = points[by_bound[k]];
    }
    Eigen::VectorXd m, v;
    bo.gp_.PredictBatch(S, &m, &v);
    for (std::size_t k = next_unsolved; k < end; ++k) {
      const auto i = static_cast<Eigen::Index>(k - next_unsolved);
      value[by_bound[k]] = bo.AcquisitionValue(m[i], v[i], nullptr, nullptr, nullptr);
      solved[by_bound[k]] = 1;
    }
    next_unsolved = end;
  }

  // Solves blocks until the `needed` best solved values beat every unsolved bound.
  void SolveUntilBestKnown(std::size_t needed) {
    std::vector<double> best_solved;
    while (next_unsolved < count) {
      Solve(kSolveBlock);
      best_solved.clear();
      for (std::size_t k = 0; k < next_unsolved; ++k) best_solved.push_back(value[by_bound[k]]);
      std::sort(best_solved.begin(), best_solved.end(), std::greater<>());
      if (next_unsolved < count && best_solved.size() >= needed &&
          best_solved[needed - 1] > bound[by_bound[next_unsolved]]) {
        break;
      }
    }
  }

  // The solved candidates by value (ties by index, as a sort of all of them would order them).
  std::vector<std::size_t> SolvedOrder() const {
    std::vector<std::size_t> order;
    for (std::size_t c = 0; c < count; ++c) {
      if (solved[c]) order.push_back(c);
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return value[a] > value[b]; });
    return order;
  }

  const BayesianOptimizer& bo;
  const std::vector<Eigen::VectorXd> points;
  const std::size_t count;
  std::vector<double> bound;           // the acquisition's upper bound per candidate
  std::vector<std::size_t> by_bound;   // candidates by bound, highest first
  std::vector<double> value;           // the exact acquisition once solved
  std::vector<char> solved;
  std::size_t next_unsolved = 0;  // by_bound[0, next_unsolved) are solved
};

Eigen::VectorXd BayesianOptimizer::Propose() {
  int best_observed = -1;
  double best_J = std::numeric_limits<double>::infinity();
  for (int i = 0; i < size(); ++i) {
    if (J_[static_cast<std::size_t>(i)] < best_J) {
      best_J = J_[static_cast<std::size_t>(i)];
      best_observed = i;
    }
  }
  if (best_observed < 0) {  // nothing to model yet
    Eigen::VectorXd u(dim_);
    for (int j = 0; j < dim_; ++j) u[j] = rng_.Uniform();
    return u;
  }
  Fit();
  if (noisy_) best_observed = BestPosteriorIndex();

  CandidateSet candidates(*this, DrawCandidates(U_[static_cast<std::size_t>(best_observed)]));
  const std::size_t needed = static_cast<std::size_t>(std::max(1, options_.acquisition_starts));
  candidates.SolveUntilBestKnown(needed);
  std::vector<std::size_t> order = candidates.SolvedOrder();
  Eigen::VectorXd next = PolishBest(candidates, order);

  // Noise-free, a repeat of an observed point teaches nothing: take the best candidate that is
  // not one (EI is ~0 there anyway; this guards the nugget-sized leftovers).
  if (!noisy_ && Observed(next)) {
    if (candidates.next_unsolved < candidates.count) {  // the whole order is needed now
      candidates.Solve(candidates.count - candidates.next_unsolved);
      order = candidates.SolvedOrder();
    }
    for (std::size_t c : order) {
      if (!Observed(candidates.points[c])) {
        next = candidates.points[c];
        break;
      }
    }
  }
  return next;
}

std::vector<Eigen::VectorXd> BayesianOptimizer::DrawCandidates(const Eigen::VectorXd& incumbent) {
  // Uniform, plus perturbations of the incumbent at three scales.
  std::vector<Eigen::VectorXd> candidates;
  const int local = std::max(1, options_.candidates / 20);
  candidates.reserve(static_cast<std::size_t>(options_.candidates + 3 * local + 1));
  for (int c = 0; c < options_.candidates; ++c) {
    Eigen::VectorXd u(dim_);
    for (int j = 0; j < dim_; ++j) u[j] = rng_.Uniform();
    candidates.push_back(u);
  }
  candidates.push_back(incumbent);
  for (double scale : kPerturbationScales) {
    for (int c = 0; c < local; ++c) {
      Eigen::VectorXd u(dim_);
      for (int j = 0; j < dim_; ++j) {
        u[j] = std::clamp(incumbent[j] + scale * rng_.Gaussian(), 0.0, 1.0);
      }
      candidates.push_back(u);
    }
  }
  return candidates;
}

Eigen::VectorXd BayesianOptimizer::PolishBest(const CandidateSet& candidates,
                                              const std::vector<std::size_t>& order) const {
  PolishObjective objective;
  objective.bo = this;
  objective.dim = dim_;
  objective.best_value = candidates.value[order[0]];
  objective.best_u = candidates.points[order[0]];
  std::vector<const Eigen::VectorXd*> polish_starts;
  const int starts = std::min<int>(options_.acquisition_starts, static_cast<int>(order.size()));
  for (int s = 0; s < starts; ++s) {
    polish_starts.push_back(&candidates.points[order[static_cast<std::size_t>(s)]]);
  }
  PolishInUnitBox(dim_, PolishThunk, &objective, polish_starts);
  return objective.best_u.cwiseMax(0.0).cwiseMin(1.0);
}

bool BayesianOptimizer::Observed(const Eigen::VectorXd& u) const {
  for (const Eigen::VectorXd& p : U_) {
    if ((u - p).cwiseAbs().maxCoeff() < 1e-12) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// BoTuner

namespace {

// The GP's unit cube u ∈ [0, 1]ⁿ over the search coordinates x (GainBox::ToSearch).
class UnitCube {
 public:
  UnitCube(const GainBox& box, bool log)
      : box_(box), log_(log), lo_(box.SearchLower(log)), width_(box.SearchUpper(log) - lo_) {}

  GainVector ToRho(const Eigen::VectorXd& u) const {
    GainVector x(box_.size());
    for (int i = 0; i < box_.size(); ++i) x[i] = lo_[i] + width_[i] * u[i];
    return box_.FromSearch(x, log_);
  }
  Eigen::VectorXd ToUnit(const GainVector& rho) const {
    const GainVector x = box_.ToSearch(rho, log_);
    Eigen::VectorXd u(box_.size());
    for (int i = 0; i < box_.size(); ++i) u[i] = std::clamp((x[i] - lo_[i]) / width_[i], 0.0, 1.0);
    return u;
  }

 private:
  const GainBox& box_;
  const bool log_;
  const GainVector lo_, width_;
};

// One run's experiments: the initial design (known ahead of its results, so run a batch at a
// time, problem.batch_threads()), then one BO proposal at a time.
class BoExperiments {
 public:
  BoExperiments(Problem& problem, const UnitCube& cube, BayesianOptimizer& bo,
                const GainVector& rho0, int design_size)
      : problem_(problem),
        cube_(cube),
        bo_(bo),
        design_(bo.InitialDesign(cube.ToUnit(rho0), design_size)),
        design_count_(static_cast<int>(design_.size())),
        design_runs_(
            problem,
            [this, &rho0](int i) {
              return i == 0 ? rho0 : GainVector(cube_.ToRho(design_[static_cast<std::size_t>(i)]));
            },
            design_count_) {}

  // Runs experiment i and adds it to the GP's data; false, with the summary's reason and
  // message, when the budget is spent or BO could not propose.
  bool RunNext(int i, TuneSummary* summary) {
    bool ran = false;
    trace_ = &proposed_trace_;
    if (i < design_count_) {
      u_ = design_[static_cast<std::size_t>(i)];
      ran = design_runs_.Next(&rho_, &trace_);
    } else if (problem_.experiments_left() > 0) {
      try {
        u_ = bo_.Propose();
      } catch (const std::exception& e) {
        summary->reason = StopReason::kFailure;
        summary->message = fmt::format("BO could not propose experiment {} ({} observations): {}",
                                       i, bo_.size(), e.what());
        return false;
      }
      rho_ = cube_.ToRho(u_);
      ran = problem_.Run(rho_, &proposed_trace_);
    }
    if (!ran) {
      summary->reason = StopReason::kBudget;
      summary->message = fmt::format(
          "the budget of {} experiments is spent after {} experiments ({} of the initial design)",
          problem_.budget(), i, std::min(i, design_count_));
      return false;
    }
    J_ = problem_.Cost(*trace_);
    bo_.Add(u_, J_);
    evaluated_.push_back(rho_);
    return true;
  }

  // The recommendation after experiment i: the best measured point during the initial design,
  // then the GP's posterior-mean minimiser (the fit is the one the next proposal uses).
  void Recommend(int i) {
    if (i + 1 < design_count_) {
      if (problem_.best_rho().allFinite()) problem_.Recommend(problem_.best_rho());
      return;
    }
    try {
      const Eigen::VectorXd best = bo_.MinimizePosteriorMean();
      if (best.size() == bo_.dim()) problem_.Recommend(cube_.ToRho(best));
    } catch (const std::exception&) {
      // A failed fit keeps the previous recommendation; Propose reports the failure.
    }
  }

  // Experiment i as IterationInfo (without its step).
  IterationInfo Info(int i) const {
    IterationInfo info;
    info.iteration = i;
    info.experiments =
        i < design_count_ ? design_runs_.experiments_through() : problem_.experiments_used();
    info.rho = rho_;
    info.J = J_;
    info.parts = problem_.Parts(*trace_);
    return info;
  }

  // ρ of observation i.
  const GainVector& evaluated(int i) const { return evaluated_[static_cast<std::size_t>(i)]; }

 private:
  Problem& problem_;
  const UnitCube& cube_;
  BayesianOptimizer& bo_;
  const std::vector<Eigen::VectorXd> design_;
  const int design_count_;
  BatchedPoints design_runs_;
  Trace proposed_trace_;
  std::vector<GainVector> evaluated_;
  // The last experiment.
  Eigen::VectorXd u_;
  GainVector rho_;
  const Trace* trace_ = nullptr;
  double J_ = 0.0;
};

}  // namespace

void BoTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                     TuneSummary* summary) {
  const int n = problem.box().size();
  const UnitCube cube(problem.box(), options_.log_gains);
  BayesianOptimizer bo(options_, n, problem.noisy(), StreamSeed(options.seed, kBoStream));
  BoExperiments experiments(problem, cube, bo, rho0,
                            options_.initial_points > 0 ? options_.initial_points
                                                        : DefaultInitialPoints(n));
  GainVector last_rho;
  for (int i = 0;; ++i) {
    if (!experiments.RunNext(i, summary)) break;
    experiments.Recommend(i);
    IterationInfo info = experiments.Info(i);
    if (i > 0) info.step = info.rho - last_rho;
    last_rho = info.rho;
    if (StopIfAsked(options, info, summary, "iteration", i)) break;
    if (i >= options.max_iterations) {
      summary->reason = StopReason::kIterations;
      summary->message = fmt::format("reached max_iterations = {}", options.max_iterations);
      break;
    }
  }

  summary->final_rho = problem.best_rho().allFinite() ? problem.best_rho() : rho0;
  if (problem.noisy()) {
    try {
      const int best = bo.BestPosteriorIndex();
      if (best >= 0) summary->final_rho = experiments.evaluated(best);
    } catch (const std::exception&) {
      // Keep the Problem's best.
    }
  }
}

}  // namespace tunebench
