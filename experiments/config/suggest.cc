#include "experiments/config/suggest.h"

#include <algorithm>
#include <cctype>

#include <fmt/format.h>

namespace tunebench {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsSeparator(char c) { return c == '-' || c == '_' || c == '.' || c == ' '; }

// `part` appears in `name` bounded by separators or the ends ("cmaes" in "pagmo-cmaes").
bool HoldsAsPart(const std::string& name, const std::string& part) {
  if (part.size() < 3) return false;
  for (std::size_t at = name.find(part); at != std::string::npos; at = name.find(part, at + 1)) {
    const bool left = at == 0 || IsSeparator(name[at - 1]);
    const bool right = at + part.size() == name.size() || IsSeparator(name[at + part.size()]);
    if (left && right) return true;
  }
  return false;
}

}  // namespace

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string NearestName(const std::string& given, const std::vector<std::string>& known) {
  // Messages quote at most a couple of hundred characters; nothing longer is a typo of a name.
  if (given.empty() || given.size() > 200) return "";
  const std::string g = Lower(given);
  std::string best;
  std::size_t best_distance = std::string::npos;
  for (const std::string& name : known) {
    if (name == given) return "";  // not misspelt
    const std::size_t d = EditDistance(g, Lower(name));
    if (d < best_distance) {
      best_distance = d;
      best = name;
    }
  }
  if (!best.empty() && best_distance <= std::max<std::size_t>(2, given.size() / 3)) return best;
  std::vector<std::string> holding;
  for (const std::string& name : known) {
    if (HoldsAsPart(Lower(name), g)) holding.push_back(name);
  }
  return holding.size() == 1 ? holding.front() : "";
}

std::string DidYouMean(const std::string& given, const std::vector<std::string>& known) {
  const std::string nearest = NearestName(given, known);
  return nearest.empty() ? "" : fmt::format("; did you mean '{}'?", nearest);
}

}  // namespace tunebench
