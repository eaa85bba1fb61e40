// "Did you mean": the nearest known name to a misspelt one (a flag, a config key or table, a
// command, a tuner or controller name), for error messages.
#pragma once

#include <string>
#include <vector>

namespace tunebench {

// Levenshtein distance (insertions, deletions, substitutions each cost 1).
std::size_t EditDistance(const std::string& a, const std::string& b);

// The name of `known` nearest to `given`, or "" when none is near enough to be a typo: within
// max(2, |given| / 3) edits (case-insensitive), or the only name that holds `given` as a
// part between separators ('cmaes' → 'pagmo-cmaes').
std::string NearestName(const std::string& given, const std::vector<std::string>& known);

// "; did you mean 'X'?" for NearestName's X, or "" (to append to a message).
std::string DidYouMean(const std::string& given, const std::vector<std::string>& known);

}  // namespace tunebench
