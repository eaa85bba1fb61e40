// The reference of a tuning-problem instance: the fixed scale every study grades on.
//
// A run's gap is (J − J*)/(J_ref − J*), with both levels fixed per instance before any run and
// the same in every study (docs/tuners.md#grading):
//   J_ref  the median noise-free J over a seeded Latin-hypercube design of kDesignPoints points
//          in the instance's start box (log coordinates for log-scale gains) — "what a random
//          start gives", independent of any run's start — capped at kReferenceCap · J*: where
//          the typical start is catastrophic (ARC's chattering starts reach 10^4–10^5 · J*) the
//          finest target 10^-8 still means J within ~10^-6 of J*;
//   J*     the best noise-free J of a reference campaign stronger than any tuner in a study:
//          the ground truth's procedure (a log grid in 2-D, multi-start BOBYQA otherwise), NLopt's
//          DIRECT-L and pagmo's IPOP-CMA-ES, each best point polished by BOBYQA;
//   precision  how sharply J* is pinned down: the spread of the polished points in ρ*'s basin —
//          the methods that reached it and two confirmation polishes from ρ* moved by ±5 % —
//          at least kRelativeFloor · J*; targets below precision/(J_ref − J*) are "not
//          gradable" and left out of every statistic. (That J* might lie in a basin no method
//          found is what beaten_reference.csv and `reference fold` are for.)
//
// The suite's references are shipped in the repository (experiments/suite/reference/*.json,
// compiled into the binary), so a fresh clone grades exactly as this one does. Each entry holds
// the instance key — a hash of the instance's effective noise-free values — and is refused when
// the instance no longer has that key (the suite changed: build a new reference version with
// `tunebench reference build`). Instances without a shipped entry (and the configuration's own
// problem) get a campaign computed here once and cached in the truth folder, flagged "local".
// No study lowers J*: a run below J* − precision is reported, and `tunebench reference fold`
// makes a new reference version from such points.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "experiments/setup/setup.h"
#include "experiments/suite/landscape.h"  // ProgressCallback, Landscape

namespace tunebench {

// One method of the campaign: its best point before and after the polish.
struct ReferenceMethod {
  std::string name;  // "truth-grid", "truth-multistart", "direct-l", "ipop-cmaes", "folded: …"
  double J = 0;      // after the BOBYQA polish
  GainVector rho;
  int experiments = 0;
};

struct InstanceReference {
  std::string problem;  // the noise-free base problem ("paper", ...) or "config"
  int instance = 1;
  std::string key;      // InstanceKey of the instance
  std::vector<std::string> names;
  double J_rho0 = 0;    // noise-free J at the instance's ρ0 (tuner.initial_gains), for the goldens
  double J_ref = 0;
  double J_design = 0;  // the design's median J (J_ref before the cap)
  int design_points = 0, design_diverged = 0;
  double J_star = 0;
  GainVector rho_star;
  double precision = 0;   // in J (absolute)
  int confirmed_by = 0;   // methods whose polished point is in ρ*'s basin (incl. the best; kBasinLog10)
  std::vector<ReferenceMethod> methods;
  int experiments = 0;
  std::string source;     // "shipped v1", "local (<file>)", ...
  double GapPrecision() const { return precision / (J_ref - J_star); }
  // Position of ρ*_i in the box, in [0, 1] (log coordinates for log-scale gains).
  std::vector<double> Positions(const GainBox& box) const;
};

// The campaign's effort; the defaults made the shipped references.
struct ReferenceCampaignOptions {
  int direct_budget_per_gain = 300;  // DIRECT-L: this × dimension experiments
  int cmaes_budget_per_gain = 300;   // IPOP-CMA-ES: this × dimension experiments
  int polish_budget_per_gain = 100;  // BOBYQA polish of each method's best
  int grid_points = 40;              // 2-D: the ground truth's log grid
};

inline constexpr int kDesignPoints = 64;
inline constexpr double kReferenceCap = 100;
inline constexpr double kRelativeFloor = 1e-12;
// Two polished points are in the same basin when every log10 coordinate is this close.
inline constexpr double kBasinLog10 = 0.1;

// The hash of what an instance's noise-free J depends on: scenario, simulation, controller,
// cost (with λ), gain space and ρ0 — not noise, tuner options or compare keys.
std::string InstanceKey(const Config& config);

// The design's median J of a noise-free set-up (J_ref before its cap): the median over the design (diverged points count as +∞; when
// more than half diverge, the largest finite J). `diverged` (may be null) counts them.
double ReferenceLevel(const StudySetup& setup, int threads, int* diverged = nullptr);

// The design point whose J is the design's median (the point "at J_design").
GainVector DesignMedianPoint(const StudySetup& setup, int threads);

// The campaign on a noise-free set-up; deterministic on any number of threads.
InstanceReference ComputeReference(const StudySetup& setup, const ReferenceCampaignOptions& options,
                                   int threads, const ProgressCallback& progress = {});

// A method's point polished by BOBYQA (ReferenceCampaignOptions::polish_budget_per_gain × n
// experiments): the folding of a point that beat the reference uses it like the campaign does.
ReferenceMethod PolishedMethod(const StudySetup& setup, const std::string& name, const GainVector& rho,
                               const ReferenceCampaignOptions& options = {});
// J*, ρ*, precision and confirmed_by from the methods (after one was added).
void SettleReference(InstanceReference* reference);

// The shipped reference entry of (base problem, instance), or null when none is shipped.
// Throws ConfigError when the shipped file is unusable.
const InstanceReference* ShippedReference(const std::string& problem, int instance);
// For this process, grade on the reference file at `path` instead of the shipped one (read and
// verified now; ConfigError naming the file and the field otherwise): `compare --reference`,
// `problems --positions --reference`, to try a reference before shipping it.
void UseReferenceFile(const std::string& path);
// Back to the shipped reference (undoes UseReferenceFile).
void UseShippedReference();
// The shipped references' version ("v1", ...) and every entry.
const std::string& ShippedReferenceVersion();
const std::vector<InstanceReference>& ShippedReferences();

// The reference of an instance: the shipped entry (its key checked against `config`; a
// mismatch is a ConfigError naming both keys and the way out), else a local campaign read from
// or written to `<cache_dir>/reference-<key>.json` (verified on reading: a file that does not
// validate is named in `note` and recomputed). `problem` is the base problem or "config" (then
// any shipped entry with the same key is used).
InstanceReference ResolveReference(const std::string& problem, int instance, const Config& config,
                                   const std::string& cache_dir, int threads, bool refresh,
                                   std::string* note);

// JSON of one entry and back (the value checks of a file read back: sizes, finiteness,
// J* <= J_ref, precision >= 0, the key's form); FromJson throws std::runtime_error naming the
// field.
nlohmann::json ReferenceToJson(const InstanceReference& reference);
InstanceReference ReferenceFromJson(const nlohmann::json& j);
// A whole reference file: {"version", "created", "campaign", "entries": [...]}.
std::string ReferenceFileText(const std::string& version, const std::vector<InstanceReference>& entries,
                              const ReferenceCampaignOptions& options);
// `campaign` (may be null) receives the file's campaign options (the defaults where absent).
std::vector<InstanceReference> ReadReferenceFile(const std::string& text, std::string* version,
                                                 ReferenceCampaignOptions* campaign = nullptr);

}  // namespace tunebench
