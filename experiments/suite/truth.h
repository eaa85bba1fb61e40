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
// does not validate is reported and recomputed, never trusted. Validating a truth means: the
// JSON parses, key and version match, its gain names are the instance's, ρ* is a finite point of
// the box, and J(ρ*) rerun on this build gives J*'s bits (a forged J* or ρ* is recomputed). The
// file is read with ReadRegularFile: a FIFO, device, folder or link in its place, or a file over
// the size a landscape of compare.grid_points can need, is a DamagedFileError naming it (exit 3;
// it cannot be replaced safely), never a hang. For a two-gain problem the file
// also holds the whole landscape (grid, parts of J, polish), which `reproduce` reads back
// (CachedLandscape) instead of recomputing it; a landscape is only trusted after two of its
// experiments have been rerun and give the same bits, so a changed simulation is noticed.
#pragma once

#include <string>
#include <vector>

#include "experiments/setup/setup.h"
#include "experiments/suite/landscape.h"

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
// Computes the truth of a (noise-free) set-up; `threads` workers, deterministic. `progress`
// (may be empty) is called with (experiments done, planned) as it goes; `landscape` (may be
// null) receives the landscape of a two-gain problem.
GroundTruth ComputeGroundTruth(const StudySetup& setup, int threads,
                               const ProgressCallback& progress = {},
                               Landscape* landscape = nullptr);
// The cached truth if valid, else computed and written to the cache (atomically). `refresh`
// recomputes anyway. `note` (may be null) receives one line when a cache file was unusable.
// While computing, a progress line is shown on a terminal (`progress`, or a default one).
GroundTruth CachedGroundTruth(const Config& config, const std::string& cache_dir, int threads,
                              bool refresh, std::string* note,
                              const ProgressCallback& progress = {});

// The landscape of a two-gain set-up on a `points` × `points` grid — ComputeLandscape on its
// noise-free runner with its λ and box, which is its ground truth when points =
// compare.grid_points — read from the truth cache of the set-up's configuration with
// compare.grid_points = points when the file holds a valid one, else computed (with `progress`)
// and written there together with the truth. Valid means: the JSON parses, key and version
// match, the sizes and λ agree, and two of its experiments (a grid point and the polished
// optimum) rerun to the same bits. `note` (may be null) receives one line naming the file when
// it existed but could not be used. `from_cache` (may be null) says which happened.
Landscape CachedLandscape(const StudySetup& setup, int points, const std::string& cache_dir,
                          int threads, bool refresh, std::string* note,
                          const ProgressCallback& progress = {}, bool* from_cache = nullptr);

// Where the commands keep the cache (relative to the working directory).
inline constexpr const char* kDefaultTruthDir = "notebooks-data/results/truth";

inline constexpr int kTruthStarts = 8;
inline constexpr int kTruthStartBudget = 150;

}  // namespace tunebench
