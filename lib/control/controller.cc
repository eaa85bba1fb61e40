#include "lib/control/controller.h"

#include <cmath>

#include <fmt/format.h>

namespace tunebench {

std::vector<std::string> Controller::gain_names() const {
  std::vector<std::string> names;
  for (const GainSpec& spec : gain_specs()) names.push_back(spec.name);
  return names;
}

GainVector Controller::DefaultGains() const {
  const std::vector<GainSpec> specs = gain_specs();
  GainVector gains(static_cast<Eigen::Index>(specs.size()));
  for (std::size_t i = 0; i < specs.size(); ++i) gains[static_cast<Eigen::Index>(i)] = specs[i].value;
  return gains;
}

bool Controller::ValidateGains(const GainVector& gains, std::string* error) const {
  if (gains.size() != num_gains()) {
    *error = fmt::format("controller '{}' expects {} gains, got {}", name(), num_gains(),
                         gains.size());
    return false;
  }
  for (Eigen::Index i = 0; i < gains.size(); ++i) {
    if (!(std::isfinite(gains[i]) && gains[i] > 0)) {
      *error = fmt::format("gain {} = {} is invalid: expected a finite number > 0",
                           gain_names()[static_cast<std::size_t>(i)], gains[i]);
      return false;
    }
  }
  return true;
}

}  // namespace tunebench
