#include "lib/model/uncertainty.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lib/core/random.h"

namespace tunebench {

SinusoidalUncertainty::SinusoidalUncertainty(std::vector<Term> terms) : terms_(std::move(terms)) {
  for (std::size_t i = 0; i < terms_.size(); ++i) {
    const Term& term = terms_[i];
    if (!std::isfinite(term.sin_amplitude) || !std::isfinite(term.cos_amplitude) ||
        !std::isfinite(term.frequency)) {
      throw std::invalid_argument(
          fmt::format("uncertainty term {} has a non-finite coefficient: expected finite "
                      "sin_amplitude, cos_amplitude and frequency",
                      i));
    }
  }
}

namespace {

bool AllFinite(const char* key, const std::vector<double>& v, double lowest, std::string* error) {
  for (double x : v) {
    if (!(std::isfinite(x) && x >= lowest)) {
      *error = fmt::format("{} = [{}] is invalid: expected finite numbers{}", key,
                           fmt::join(v, ", "), lowest > -HUGE_VAL ? " >= 0" : "");
      return false;
    }
  }
  return true;
}

}  // namespace

bool SinusoidalUncertainty::Options::IsValid(std::string* error) const {
  if (sin_amplitude.size() != frequency.size() || cos_amplitude.size() != frequency.size()) {
    *error = fmt::format(
        "sin_amplitude, cos_amplitude and frequency have {}, {} and {} entries: expected one "
        "length, one entry per parameter",
        sin_amplitude.size(), cos_amplitude.size(), frequency.size());
    return false;
  }
  return AllFinite("sin_amplitude", sin_amplitude, -HUGE_VAL, error) &&
         AllFinite("cos_amplitude", cos_amplitude, -HUGE_VAL, error) &&
         AllFinite("frequency", frequency, -HUGE_VAL, error);
}

std::vector<SinusoidalUncertainty::Term> SinusoidalUncertainty::Options::terms() const {
  std::vector<Term> out;
  for (std::size_t i = 0; i < frequency.size(); ++i) {
    out.push_back({sin_amplitude[i], cos_amplitude[i], frequency[i]});
  }
  return out;
}

bool ConstantOffsetUncertainty::Options::IsValid(std::string* error) const {
  return AllFinite("offsets", offsets, -HUGE_VAL, error);
}

bool RandomOffsetOptions::IsValid(std::string* error) const {
  return AllFinite("bounds", bounds, 0.0, error);
}

std::shared_ptr<SinusoidalUncertainty> SinusoidalUncertainty::Paper() {
  return std::make_shared<SinusoidalUncertainty>(
      std::vector<Term>{{0.1, 0.0, 0.5}, {0.0, 0.05, 0.5}});
}

void SinusoidalUncertainty::TrueParameters(double t, const ParameterVector& nominal,
                                           ParameterVector* p) const {
  *p = nominal;
  for (std::size_t i = 0; i < terms_.size(); ++i) {
    const Term& term = terms_[i];
    const double phase = term.frequency * t;
    double delta = 0.0;
    if (term.sin_amplitude != 0.0) delta += term.sin_amplitude * std::sin(phase);
    if (term.cos_amplitude != 0.0) delta += term.cos_amplitude * std::cos(phase);
    (*p)[static_cast<Eigen::Index>(i)] += delta;
  }
}

ConstantOffsetUncertainty::ConstantOffsetUncertainty(std::vector<double> offsets)
    : offsets_(std::move(offsets)) {
  for (std::size_t i = 0; i < offsets_.size(); ++i) {
    if (!std::isfinite(offsets_[i])) {
      throw std::invalid_argument(
          fmt::format("uncertainty offset {} = {} is invalid: expected a finite number", i,
                      offsets_[i]));
    }
  }
}

void ConstantOffsetUncertainty::TrueParameters(double, const ParameterVector& nominal,
                                               ParameterVector* p) const {
  *p = nominal;
  for (std::size_t i = 0; i < offsets_.size(); ++i) (*p)[static_cast<Eigen::Index>(i)] += offsets_[i];
}

std::shared_ptr<ConstantOffsetUncertainty> MakeRandomOffsetUncertainty(
    const std::vector<double>& bounds, std::uint64_t seed) {
  Random rng(StreamSeed(seed, 0));
  std::vector<double> offsets;
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    if (!(std::isfinite(bounds[i]) && bounds[i] >= 0)) {
      throw std::invalid_argument(fmt::format(
          "uncertainty bound {} = {} is invalid: expected a finite number >= 0", i, bounds[i]));
    }
    offsets.push_back(rng.Uniform(-bounds[i], bounds[i]));
  }
  return std::make_shared<ConstantOffsetUncertainty>(std::move(offsets));
}

}  // namespace tunebench
