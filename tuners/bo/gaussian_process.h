// Gaussian-process regression with a Matérn 5/2 kernel, one length scale per input (ARD), for
// the Bayesian-optimisation tuner (tuners/bo/bo_tuner.h). Everything on Eigen; NLopt fits the
// hyper-parameters.
//
//   k(x, x') = s² (1 + √5 r + 5r²/3) exp(−√5 r),   r² = Σ_i (x_i − x'_i)² / ℓ_i²
//   y = f(x) + ε,   f ~ GP(0, k),   ε ~ N(0, σ²)
//
// on standardised outputs z = (y − c)/s_y when Options::standardize (else z = y): s_y is the
// sample standard deviation of the data (1 when fewer than 2 points or no spread) and the centre
// c, the prior mean far from the data, is the sample mean (Center::kMean) or, pessimistically,
// the largest observed y (Center::kMax: unexplored regions are presumed as bad as the worst
// point seen, which keeps minimising acquisitions from chasing the prior's variance into every
// unexplored corner).
// Hyper-parameters θ = [log ℓ_1 … log ℓ_d, log s², log σ²] (s² and σ² in z units), within the
// bounds of Options; they are chosen by maximising the log marginal likelihood
//
//   log p(z | θ) = −½ zᵀ K⁻¹ z − ½ log |K| − (n/2) log 2π,   K = k(X, X) + σ² I,
//   ∂/∂θ_j = ½ tr((α αᵀ − K⁻¹) ∂K/∂θ_j),   α = K⁻¹ z,
//
// with NLopt's LD_LBFGS and these analytic gradients, from the previous fit's θ (a warm start;
// the default θ before the first fit) and Options::fit_starts random starts: the warm start
// carries the best optimum forward, so over successive fits the random starts accumulate.
// When !learn_noise, σ² stays at Options::noise_variance (for a noise-free simulation: a
// nugget). K is factorised by Cholesky; if that fails or leaves a pivot L_ii² below 1e-12 · s²
// (coincident points with a tiny nugget), jitter (1e-10 · s², ×10 per try, up to 1e-2 · s²) is
// added to the diagonal and the amount is kept (jitter()). SetData with the old points first and
// new ones after, at an unchanged θ (BO between hyper-parameter fits), borders the factor
// instead: O(n²) per new point rather than O(n³), the same posterior to rounding; a new pivot
// that fails the test above falls back to the full factorisation.
//
// Predictions are of the latent f (no σ²) in the units of y: mean c + s_y k*ᵀ α, variance
// s_y² (s² − k*ᵀ K⁻¹ k*) clamped at 0, with their gradients in x for the acquisition's optimiser.
// Inputs are expected in the unit cube (the length-scale bounds are sized for it). The const
// methods share a workspace: one GaussianProcess must not be used by two threads at once.
#pragma once

#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "lib/core/random.h"

namespace tunebench {

class GaussianProcess {
 public:
  enum class Center { kMean, kMax };
  struct Options {
    bool standardize = true;
    Center center = Center::kMean;   // standardize: centre outputs on their mean or their max
    double min_length_scale = 1e-2;  // ℓ bounds, input units (the unit cube)
    double max_length_scale = 1e1;
    double min_signal_variance = 1e-2;  // s² bounds, z units
    double max_signal_variance = 1e2;
    bool learn_noise = true;
    double noise_variance = 1e-6;      // learned: its lower bound (the floor); else its value
    double max_noise_variance = 1.0;   // learned: its upper bound (z units)
    int fit_starts = 3;                // random starts of the fit, besides the warm start
    int fit_max_evaluations = 150;     // LML evaluations per start
  };

  GaussianProcess(int dim, const Options& options);

  int dim() const { return dim_; }
  int size() const { return static_cast<int>(y_.size()); }
  const Options& options() const { return options_; }

  // X: dim × n, one point per column; y: n values. Standardises y and factorises K at the
  // current θ.
  void SetData(const Eigen::MatrixXd& X, const Eigen::VectorXd& y);

  // θ = [log ℓ (dim), log s², log σ²]: the default (ℓ = 0.3, s² = 1, σ² = noise_variance), its
  // bounds, the current value.
  Eigen::VectorXd DefaultHyperparameters() const;
  Eigen::VectorXd LowerBounds() const;
  Eigen::VectorXd UpperBounds() const;
  const Eigen::VectorXd& hyperparameters() const { return theta_; }
  void SetHyperparameters(const Eigen::VectorXd& theta);  // refactorises

  // Maximises the log marginal likelihood (see above); sets θ to the best found and returns its
  // value. Draws the random starts from rng; from the second call on, starts from the last fit.
  double FitHyperparameters(Random& rng);
  double FitHyperparameters(Random& rng, int random_starts);  // another number of random starts

  // log p(z | θ) on the current data, and its gradient in θ (dim + 2 entries; the noise entry is
  // filled even when the noise is not learned). −∞ when K cannot be factorised.
  double LogMarginalLikelihood(const Eigen::VectorXd& theta, Eigen::VectorXd* gradient) const;

  // Posterior of the latent f at x (units of y), optionally with gradients in x. variance may be
  // null: the mean alone costs O(n), the variance O(n²).
  void Predict(const Eigen::VectorXd& x, double* mean, double* variance,
               Eigen::VectorXd* mean_gradient = nullptr,
               Eigen::VectorXd* variance_gradient = nullptr) const;
  // The same at every column of U (dim × m), with matrix operations. variance may be null (the
  // means alone cost O(nm), the variances O(n²m)). variance_bound, when given, receives an upper
  // bound of each variance in O(nm): the variance given only the 8 observations most correlated
  // with the point (conditioning on more data never raises it), plus 1e-4 s_y² s² for rounding.
  void PredictBatch(const Eigen::MatrixXd& U, Eigen::VectorXd* mean, Eigen::VectorXd* variance,
                    Eigen::VectorXd* variance_bound = nullptr) const;

  double output_mean() const { return y_mean_; }  // the centre c
  double output_scale() const { return y_scale_; }
  double jitter() const { return jitter_; }  // added to K's diagonal in the current factor
  int last_fit_evaluations() const { return last_fit_evaluations_; }  // LML evaluations
  // O(n³) factorisations of K so far (SetData, SetHyperparameters); appended observations at
  // the same θ border the factor instead, O(n²) a point.
  int factorizations() const { return factorizations_; }

  // (1 + √5 r + 5r²/3) exp(−√5 r).
  static double Matern52(double r);

 private:
  // K_f + (σ² + jitter) I factorised (K_f = k(X, X) at θ); false when even the largest jitter
  // fails.
  bool Factorize(const Eigen::MatrixXd& K, const Eigen::VectorXd& theta,
                 Eigen::LLT<Eigen::MatrixXd>* llt, double* jitter) const;
  // K_f = k(X, X) at θ (no noise) and, when G is given, the common factor of ∂K_f/∂log ℓ_i.
  void KernelMatrices(const Eigen::VectorXd& theta, Eigen::MatrixXd* K, Eigen::ArrayXXd* G) const;
  void Refactorize();
  // The factored matrix's diagonal at θ, the same at every observation: s² + σ² + jitter.
  double FactorDiagonal() const;
  // PredictBatch's variance bound (z units) for the point whose kernel column is k.
  double NearestVarianceBound(const Eigen::Ref<const Eigen::VectorXd>& k, double s2,
                              const Eigen::ArrayXd& inv_ell2) const;
  // Borders the factor of the first old_n observations with the others (θ and jitter kept);
  // false, leaving L_ alone, when a pivot fails Factorize's test.
  bool ExtendFactor(int old_n);

  int dim_;
  Options options_;
  Eigen::MatrixXd X_;
  std::vector<Eigen::ArrayXXd> sqdist_;  // per input: (x_i,a − x_i,b)², n × n
  Eigen::VectorXd y_, z_;
  double y_mean_ = 0.0, y_scale_ = 1.0;
  Eigen::VectorXd theta_;
  Eigen::MatrixXd L_;  // lower Cholesky factor of K_f + (σ² + jitter) I at θ
  Eigen::VectorXd alpha_;
  double jitter_ = 0.0;
  bool factorized_ = false;
  bool fitted_ = false;  // FitHyperparameters has run (θ is a warm start)
  int last_fit_evaluations_ = 0;
  int factorizations_ = 0;
  // Reused n × n buffers of the likelihood and factorisation (one GP is used by one thread).
  struct Workspace {
    Eigen::ArrayXXd r2, r, e, G;
    Eigen::MatrixXd K, A, W, Linv;
    Eigen::LLT<Eigen::MatrixXd> llt;
  };
  mutable Workspace ws_;
};

}  // namespace tunebench
