#include "lib/control/controller.h"

#include <cmath>

#include <fmt/format.h>

namespace tunebench {

bool Controller::ValidateGains(const GainVector& gains, std::string* error) const {
  const std::vector<std::string> names = gain_names();
  if (gains.size() != static_cast<Eigen::Index>(names.size())) {
    *error = fmt::format("controller '{}' expects {} gains, got {}", name(), names.size(),
                         gains.size());
    return false;
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    const double g = gains[static_cast<Eigen::Index>(i)];
    if (!(std::isfinite(g) && g > 0)) {
      *error = fmt::format("gain {} = {} is invalid: expected a finite number > 0", names[i], g);
      return false;
    }
  }
  return true;
}

}  // namespace tunebench
