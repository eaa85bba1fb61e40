#include "lib/model/mechanical_system.h"

#include <cmath>

#include <fmt/format.h>

namespace tunebench {

std::string MechanicalSystem::ParameterProblem(const ParameterVector& p) const {
  const ParameterVector nominal = nominal_parameters();
  const std::vector<std::string> names = parameter_names();
  if (p.size() != nominal.size()) {
    return fmt::format("{} parameters, expected {} (system '{}')", p.size(), nominal.size(), name());
  }
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const std::string label =
        static_cast<std::size_t>(i) < names.size() ? names[static_cast<std::size_t>(i)]
                                                   : fmt::format("p{}", i + 1);
    const bool positive = nominal[i] > 0;
    if (!std::isfinite(p[i]) || (positive ? !(p[i] > 0) : !(p[i] >= 0))) {
      return fmt::format("{} = {:.6g} kg (nominal {:.6g} kg): expected a {} mass", label, p[i],
                         nominal[i], positive ? "positive" : "non-negative");
    }
  }
  return "";
}

}  // namespace tunebench
