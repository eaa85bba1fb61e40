// Uncertainty models: how the true physical parameters differ from the nominal ones (docs/model.md).
//
// A model maps (t, nominal p̄) to the true p(t) that the simulation integrates. Controllers
// never see it. Parameters enter M and Q as they stand (no ṁ terms, as in the paper).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lib/core/types.h"

namespace tunebench {

class UncertaintyModel {
 public:
  virtual ~UncertaintyModel() = default;
  virtual std::string name() const = 0;
  // p(t) from p̄ (same size). Must be cheap: it runs at every integrator stage.
  virtual void TrueParameters(double t, const ParameterVector& nominal,
                              ParameterVector* p) const = 0;
  // How many parameters the model expects; 0 means any number.
  virtual int num_parameters() const { return 0; }
};

// p = p̄.
class NoUncertainty final : public UncertaintyModel {
 public:
  std::string name() const override { return "none"; }
  void TrueParameters(double, const ParameterVector& nominal, ParameterVector* p) const override {
    *p = nominal;
  }
};

// p_i = p̄_i + a_i sin(ω_i t) + b_i cos(ω_i t). The paper's masses: a = [0.1, 0],
// b = [0, 0.05], ω = [0.5, 0.5]  (Δm1 = 0.1 sin(t/2), Δm2 = 0.05 cos(t/2)).
class SinusoidalUncertainty final : public UncertaintyModel {
 public:
  struct Term {
    double sin_amplitude = 0.0;  // a_i
    double cos_amplitude = 0.0;  // b_i
    double frequency = 0.0;      // ω_i [rad/s]
  };
  // The config's form: one list per coefficient, one entry per parameter.
  struct Options {
    std::vector<double> sin_amplitude, cos_amplitude, frequency;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("sin_amplitude", &sin_amplitude,
              "a_i: Δp_i = a_i sin(ω_i t) + b_i cos(ω_i t), one per parameter");
      v.Field("cos_amplitude", &cos_amplitude, "b_i, one per parameter");
      v.Field("frequency", &frequency, "ω_i [rad/s], one per parameter");
    }
    // The three lists finite and of one length.
    bool IsValid(std::string* error) const;
    std::vector<Term> terms() const;
  };
  explicit SinusoidalUncertainty(std::vector<Term> terms);
  static std::shared_ptr<SinusoidalUncertainty> Paper();

  std::string name() const override { return "sinusoid"; }
  void TrueParameters(double t, const ParameterVector& nominal,
                      ParameterVector* p) const override;
  int num_parameters() const override { return static_cast<int>(terms_.size()); }
  const std::vector<Term>& terms() const { return terms_; }

 private:
  std::vector<Term> terms_;
};

// p = p̄ + Δ with a constant Δ.
class ConstantOffsetUncertainty final : public UncertaintyModel {
 public:
  struct Options {
    std::vector<double> offsets;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("offsets", &offsets, "Δp_i, one per parameter");
    }
    bool IsValid(std::string* error) const;  // finite offsets
  };
  explicit ConstantOffsetUncertainty(std::vector<double> offsets);
  std::string name() const override { return "constant"; }
  void TrueParameters(double t, const ParameterVector& nominal,
                      ParameterVector* p) const override;
  int num_parameters() const override { return static_cast<int>(offsets_.size()); }
  const std::vector<double>& offsets() const { return offsets_; }

 private:
  std::vector<double> offsets_;
};

// Constant offsets drawn once, uniformly in [−bounds_i, bounds_i] (MakeRandomOffsetUncertainty).
struct RandomOffsetOptions {
  std::vector<double> bounds;
  std::uint64_t seed = 0;
  template <class Visitor>
  void VisitFields(Visitor& v) {
    v.Field("bounds", &bounds, "Δp_i uniform in [−bounds_i, bounds_i], one per parameter");
    v.Field("seed", &seed, "seed of the one draw");
  }
  bool IsValid(std::string* error) const;  // finite bounds >= 0
};

// Constant offsets drawn once, uniformly in [−bound_i, bound_i], from stream 0 of `seed`.
// The same seed gives the same plant on any machine.
std::shared_ptr<ConstantOffsetUncertainty> MakeRandomOffsetUncertainty(
    const std::vector<double>& bounds, std::uint64_t seed);

}  // namespace tunebench
