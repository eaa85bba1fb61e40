// Ground truth of a tuning problem: J* and ρ* on its gain box, computed once and cached on disk.
//
// Procedure (docs/tuners.md#ground-truth), noise-free, with the problem's λ:
//   2 gains:  a G × G log grid (G = compare.grid_points) + a compass polish in log gains;
//   n gains:  LN_BOBYQA (NLopt, log gains) from kStarts seeded starts (ρ0 first, then
//             log-uniform in the box), kStartBudget experiments each; the best end point.
// The benchmark then takes the lower of J* and the best noise-free J of any of its runs, as COCO
// does when f_opt is not known in closed form.
//
// The cache file is <cache_dir>/<key>.json, key = a hash of the problem's effective values
// (scenario, simulation, controller, gain space, λ) and of the procedure's version; a file that
// does not validate is reported and recomputed, never trusted.
#pragma once

#include <string>
#include <vector>

#include "experiments/setup/setup.h"

namespace tunebench {

struct GroundTruth {
  std::string key;
  std::vector<std::string> names;
  GainVector rho_star;
  double J_star = 0;
  int experiments = 0;
  std::string procedure;  // one sentence
  bool from_cache = false;
};

// The hash of what the truth depends on (not the tuner, the noise or the compare keys other than
// compare.grid_points).
std::string TruthKey(const Config& config);
// Computes the truth of a (noise-free) set-up; `threads` workers, deterministic.
GroundTruth ComputeGroundTruth(const StudySetup& setup, int threads);
// The cached truth if valid, else computed and written to the cache (atomically). `refresh`
// recomputes anyway. `note` (may be null) receives one line when a cache file was unusable.
GroundTruth CachedGroundTruth(const Config& config, const std::string& cache_dir, int threads,
                              bool refresh, std::string* note);

inline constexpr int kTruthStarts = 8;
inline constexpr int kTruthStartBudget = 150;

}  // namespace tunebench
