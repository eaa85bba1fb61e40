// The files of `tunebench compare`: tidy CSVs, SUMMARY.md, the IOHprofiler export, the manifest.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/csv.h"
#include "experiments/io/figures.h"
#include "experiments/io/gzip.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/suite/problems.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{:.4g}", v) : (v > 0 ? "∞" : "—"); }

std::string Gains(const std::vector<std::string>& names, const GainVector& v) {
  std::vector<std::string> items;
  for (Eigen::Index i = 0; i < v.size() && i < static_cast<Eigen::Index>(names.size()); ++i) {
    items.push_back(fmt::format("{}={}", names[static_cast<std::size_t>(i)], v[i]));
  }
  return fmt::format("{}", fmt::join(items, ";"));
}

// Every experiment of every run (tidy: one row per experiment), gzipped: problem, instance,
// tuner, repetition, experiment, one column per gain name of the study (empty where a problem
// has no such gain), the measured J, the noise-free J, whether it completed and whether a
// reference was injected. Runs read from a compact archive have no rows and are not listed.
void WriteExperiments(const CompareResult& result, const fs::path& out) {
  std::vector<std::string> names;
  for (const CompareInstance& inst : result.instances) {
    for (const std::string& n : inst.setup->gains.names) {
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    }
  }
  std::vector<std::string> header;  // a gain name from a URDF may hold a comma
  for (const std::string& n : names) header.push_back(CsvField(n));
  std::string csv = fmt::format("problem,instance,tuner,repetition,experiment,{},J,J_clean,completed,injected\n",
                                fmt::join(header, ","));
  auto number = [](double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string("inf"); };
  for (const CompareRun& run : result.runs) {
    const CompareInstance& inst = result.instances[run.instance];
    std::vector<int> column(names.size(), -1);
    for (std::size_t k = 0; k < names.size(); ++k) {
      const auto& mine = inst.setup->gains.names;
      const auto it = std::find(mine.begin(), mine.end(), names[k]);
      if (it != mine.end()) column[k] = static_cast<int>(it - mine.begin());
    }
    for (std::size_t e = 0; e < run.rows.size(); ++e) {
      const ExperimentRow& row = run.rows[e];
      csv += fmt::format("{},{},{},{},{}", inst.problem, inst.instance, run.tuner, run.repetition, e + 1);
      for (int c : column) csv += c < 0 ? std::string(",") : fmt::format(",{}", row.rho[c]);
      csv += fmt::format(",{},{},{},{}\n", number(row.J), number(row.J_clean), row.ok ? 1 : 0, row.injected ? 1 : 0);
    }
  }
  WriteFileAtomically(out / "experiments.csv.gz", Gzip(csv));
}

void WriteRuns(const CompareResult& result, const fs::path& out) {
  WriteFileAtomically(out / "curves.csv", [&](std::ostream& s) {
    // The recommendation's values (the primary record) first, the oracle's beside them.
    s << "problem,instance,dimension,tuner,repetition,experiments,recommended_J,recommended_gap,oracle_best_J,oracle_gap\n";
    for (const CompareRun& run : result.runs) {
      const CompareInstance& inst = result.instances[run.instance];
      for (std::size_t e = 0; e < run.best_clean.size(); ++e) {
        s << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", inst.problem, inst.instance, inst.dimension,
                         run.tuner, run.repetition, e + 1, run.recommended_clean[e],
                         result.Gap(run, run.recommended_clean[e]), run.best_clean[e],
                         result.Gap(run, run.best_clean[e]));
      }
    }
  });
  WriteFileAtomically(out / "runs.csv", [&](std::ostream& s) {
    s << "problem,instance,dimension,tuner,repetition,J0,start_gap,J_ref,J_star,experiments,recommended_J,"
         "recommended_gap,oracle_best_J,oracle_gap,reason,diverged,peak_error,peak_torque,wall_s,"
         "experiment_s,start,recommendation,message\n";
    for (const CompareRun& run : result.runs) {
      const CompareInstance& inst = result.instances[run.instance];
      const auto& names = inst.setup->gains.names;
      const double best = run.best_clean.empty() ? INFINITY : run.best_clean.back();
      const double rec = run.recommended_clean.empty() ? INFINITY : run.recommended_clean.back();
      std::string msg = run.message;
      std::replace(msg.begin(), msg.end(), '"', '\'');
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
                       inst.problem, inst.instance, inst.dimension, run.tuner, run.repetition, run.J0,
                       result.Gap(run, run.J0), inst.reference.J_ref, inst.reference.J_star,
                       run.experiments, rec, result.Gap(run, rec), best, result.Gap(run, best),
                       run.reason, run.diverged, run.peak_error,
                       run.peak_torque, run.wall_seconds, run.experiment_seconds,
                       Gains(names, run.rho0), Gains(names, run.recommended), msg);
    }
  });
  WriteFileAtomically(out / "reference.csv", [&](std::ostream& s) {
    s << "problem,instance,dimension,noise_sigma,lambda,J_ref,J_star,precision,gap_precision,"
         "not_gradable_targets,confirmed_by,key,source,rho_star,positions\n";
    for (const CompareInstance& inst : result.instances) {
      const InstanceReference& ref = inst.reference;
      const auto fine = std::count_if(result.targets.begin(), result.targets.end(),
                                      [&](double t) { return t < inst.gap_precision(); });
      std::vector<std::string> positions;
      for (double p : ref.Positions(inst.setup->gains.box)) positions.push_back(fmt::format("{:.3f}", p));
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},\"{}\",{},{}\n", inst.problem, inst.instance,
                       inst.dimension, inst.noise_sigma, inst.setup->lambda.value, ref.J_ref, ref.J_star,
                       ref.precision, inst.gap_precision(), fine, ref.confirmed_by, ref.key, ref.source,
                       Gains(ref.names, ref.rho_star), fmt::join(positions, ";"));
    }
  });
  WriteFileAtomically(out / "beaten_reference.csv", [&](std::ostream& s) {
    s << "problem,instance,tuner,repetition,J,J_star,precision,rho\n";
    for (const ReferenceBeater& b : result.beaters) {
      const CompareInstance& inst = result.instances[b.instance];
      s << fmt::format("{},{},{},{},{},{},{},{}\n", inst.base, inst.instance, b.tuner, b.repetition, b.J,
                       inst.reference.J_star, inst.reference.precision, Gains(inst.reference.names, b.rho));
    }
  });
}

void WriteStatistics(const CompareResult& result, const fs::path& out) {
  std::ostringstream fb, ft, ecdf, rank;
  fb << "problem,tuner,budget,median_gap,q25_gap,q75_gap,oracle_median_gap\n";
  ft << "problem,tuner,target,gradable_runs,success_rate,ert,ert_lo95,ert_hi95\n";
  ecdf << "scope,tuner,experiments,fraction\n";
  auto ecdf_rows = [&](const std::string& scope, const TunerStatistics& st) {
    for (std::size_t e = 0; e < st.ecdf.size(); ++e) ecdf << fmt::format("{},{},{},{}\n", scope, st.tuner, e + 1, st.ecdf[e]);
  };
  for (const TunerStatistics& st : result.statistics) {
    for (const auto& b : st.fixed_budget) {
      fb << fmt::format("{},{},{},{},{},{},{}\n", st.problem, st.tuner, b.budget, b.median, b.q25, b.q75, b.oracle_median);
    }
    for (const auto& t : st.fixed_target) {
      if (t.gradable_runs == 0) {  // no instance of the problem can grade this target
        ft << fmt::format("{},{},{},0,,,,\n", st.problem, st.tuner, t.target);
        continue;
      }
      ft << fmt::format("{},{},{},{},{},{},{},{}\n", st.problem, st.tuner, t.target, t.gradable_runs,
                        t.success_rate, t.ert, t.ert_lo95, t.ert_hi95);
    }
    ecdf_rows(st.problem, st);
  }
  for (const auto& [scope, st] : result.pooled) ecdf_rows(scope, st);
  rank << "scope,tuner,applicable,problems,ecdf_area,rank,rank_lo95,rank_hi95\n";
  for (const RankEntry& r : result.ranking) {
    if (!r.applicable) {
      rank << fmt::format("{},{},0,{},,,,\n", r.scope, r.tuner, r.problems);
      continue;
    }
    rank << fmt::format("{},{},1,{},{},{},{},{}\n", r.scope, r.tuner, r.problems, r.area, r.rank, r.rank_lo, r.rank_hi);
  }
  WriteFileAtomically(out / "fixed_budget.csv", fb.str());
  WriteFileAtomically(out / "fixed_target.csv", ft.str());
  WriteFileAtomically(out / "ecdf.csv", ecdf.str());
  WriteFileAtomically(out / "ranking.csv", rank.str());
}

// IOHprofiler's format (docs/tuners.md#ioh-export), as IOHanalyzer's reader loads it: per
// tuner a folder with one .info per problem ("function", funcId = the problem's stable id in
// the suite, ProblemId) and one .dat per (problem, dimension); a block per run with a line at
// every improvement of the best-so-far value and at its last experiment. Values are
// J − J* with the shipped reference, floored at the reference's precision (a log axis shows
// them; nothing below the precision is meaningful).
void WriteIohExport(const CompareResult& result, const fs::path& out) {
  for (const std::string& tuner : result.tuners) {
    for (const std::string& problem : result.problems) {
      const int id = ProblemId(problem);
      std::ostringstream info, dat;
      int dimension = 0;
      std::vector<std::string> entries;
      for (const CompareRun& run : result.runs) {
        const CompareInstance& inst = result.instances[run.instance];
        if (run.tuner != tuner || inst.problem != problem || run.best_clean.empty()) continue;
        dimension = inst.dimension;
        auto value = [&](double J) {
          return std::max(J - inst.reference.J_star, inst.reference.precision);
        };
        dat << "\"function evaluation\" \"best-so-far f(x)\"\n";
        double last = INFINITY;
        std::size_t written = 0;
        for (std::size_t e = 0; e < run.best_clean.size(); ++e) {
          if (!std::isfinite(run.best_clean[e])) continue;  // nothing finite yet
          const double f = value(run.best_clean[e]);
          if (f < last || e + 1 == run.best_clean.size()) {
            dat << fmt::format("{} {:.10e}\n", e + 1, f);
            ++written;
          }
          last = std::min(last, f);
        }
        if (written == 0) dat << fmt::format("{} {:.10e}\n", run.best_clean.size(), 1e300);  // never finite
        const double final_f = std::isfinite(run.best_clean.back()) ? value(run.best_clean.back()) : 1e300;
        entries.push_back(fmt::format("{}:{}|{:.10e}", inst.instance, run.best_clean.size(), final_f));
      }
      if (entries.empty()) continue;
      const std::string data = fmt::format("data_f{}_{}/IOHprofiler_f{}_DIM{}.dat", id, problem, id, dimension);
      info << fmt::format("suite = \"tunebench\", funcId = {}, funcName = \"{}\", DIM = {}, maximization = F, "
                          "algId = \"{}\", algInfo = \"noise-free J - J* of the best evaluated point floored at the reference precision; evaluations = experiments\"\n%\n{}, {}\n",
                          id, problem, dimension, tuner, data, fmt::join(entries, ", "));
      WriteFileAtomically(out / "ioh" / tuner / fmt::format("IOHprofiler_f{}_{}.info", id, problem), info.str());
      WriteFileAtomically(out / "ioh" / tuner / data, dat.str());
    }
  }
}

std::string Table(const CompareResult& result, const std::string& problem, const Config& config) {
  std::ostringstream r;
  r << "| tuner |";
  int budget = result.budget;
  for (const CompareInstance& inst : result.instances) {
    if (inst.problem == problem) budget = inst.budget();
  }
  const std::vector<int> budgets = Budgets(config, budget);
  for (int b : budgets) r << fmt::format(" gap at {} |", b);
  for (double t : config.compare.targets) r << fmt::format(" ≤ {:g}: success · ERT [95 %] |", t);
  r << "\n|---|";
  for (std::size_t i = 0; i < budgets.size() + config.compare.targets.size(); ++i) r << "---|";
  r << "\n";
  for (const TunerStatistics& st : result.statistics) {
    if (st.problem != problem) continue;
    r << "| " << st.tuner << " |";
    for (const auto& b : st.fixed_budget) r << fmt::format(" {} [{}, {}] |", Num(b.median), Num(b.q25), Num(b.q75));
    for (const auto& t : st.fixed_target) {
      if (t.gradable_runs == 0) {
        r << " not gradable |";
        continue;
      }
      r << fmt::format(" {:.0f} % · {} [{}, {}] |", 100 * t.success_rate, Num(t.ert), Num(t.ert_lo95), Num(t.ert_hi95));
    }
    r << "\n";
  }
  return r.str();
}

// Per problem, the gentlest tuner first: fewest diverged experiments, then the smallest peak torque.
std::string CostTable(const CompareResult& result) {
  std::ostringstream r;
  r << "| problem | tuner | diverged experiments per run | worst peak abs(f) [rad] | worst peak abs(τ) [N·m] | time outside experiments |\n|---|---|---|---|---|---|\n";
  std::vector<const TunerStatistics*> rows;
  for (const TunerStatistics& st : result.statistics) rows.push_back(&st);
  std::stable_sort(rows.begin(), rows.end(), [&](const TunerStatistics* a, const TunerStatistics* b) {
    const auto pa = std::find(result.problems.begin(), result.problems.end(), a->problem);
    const auto pb = std::find(result.problems.begin(), result.problems.end(), b->problem);
    if (pa != pb) return pa < pb;
    if (a->mean_diverged != b->mean_diverged) return a->mean_diverged < b->mean_diverged;
    return a->worst_peak_torque < b->worst_peak_torque;
  });
  for (const TunerStatistics* row : rows) {
    const TunerStatistics& st = *row;
    r << fmt::format("| {} | {} | {:.2f} | {:.4g} | {:.4g} | {:.1f} % |\n", st.problem, st.tuner, st.mean_diverged,
                     st.worst_peak_error, st.worst_peak_torque,
                     st.wall_seconds > 0 ? 100 * (st.wall_seconds - st.experiment_seconds) / st.wall_seconds : 0.0);
  }
  return r.str();
}

std::string Summary(const CompareResult& result, const Config& config) {
  std::ostringstream md;
  md << "# Tuner comparison\n\n"
     << fmt::format("Generated by `tunebench compare` on {} (commit {}): {} tuners × {} problem "
                    "instances × {} repetitions, {} experiments per run, {:.1f} s on {} "
                    "threads; reference {}.\n\n",
                    UtcNow(), BuildInfo()["git_commit"].get<std::string>(), result.tuners.size(),
                    result.instances.size(), result.repetitions,
                    result.budget_per_gain > 0 ? fmt::format("{} × dimension", result.budget_per_gain)
                                               : fmt::format("{}", result.budget),
                    result.wall_seconds, result.threads, ShippedReferenceVersion())
     << "Every value is noise-free and graded on what a user would get: the noise-free J of the "
        "tuner's recommendation after each experiment (formed from those experiments), whatever "
        "noise its experiments carried; `oracle_*` columns hold the best noise-free J among the "
        "points it evaluated, which a tuner cannot know under noise. Gap = (J − J*)/(J_ref − J*) "
        "with the instance's fixed reference (`reference.csv`): J_ref the median J over a seeded "
        "design in the start box, J* from the reference campaign, the same in every study. "
        "Targets 10^2 … 10^-8 (51); those finer than an instance's precision are not gradable "
        "there and left out. ERT follows COCO (experiments spent until the target or until the "
        "run stopped, over successes); the ECDFs use COCO's simulated restarts for runs that "
        "stopped early.\n\n";
  for (const std::string& n : result.notes) md << "- " << n << "\n";
  if (!result.beaters.empty()) {
    md << fmt::format("- **{} run(s) beat the reference by more than its precision** (`beaten_reference.csv`; "
                      "fold them into a new reference version with `tunebench reference fold`):",
                      result.beaters.size());
    for (const ReferenceBeater& b : result.beaters) {
      const CompareInstance& inst = result.instances[b.instance];
      md << fmt::format(" {} on {} instance {} repetition {}: J = {:.10g} < J* = {:.10g} at {};", b.tuner,
                        inst.problem, inst.instance, b.repetition, b.J, inst.reference.J_star,
                        Gains(inst.reference.names, b.rho));
    }
    md << "\n";
  }
  if (!result.skipped.empty()) md << "Not run: " << fmt::format("{}", fmt::join(result.skipped, "; ")) << ".\n\n";
  md << "\n![Convergence per problem](convergence.png)\n\n![Runtime ECDF per dimension](ecdf.png)\n\n"
     << "## Ranking\n\nBy the exact area under the runtime ECDF of the recommendations, pooled over "
        "a scope's problems and their gradable targets (log experiments; 1 = every target at "
        "once); only tuners that ran every problem of the scope are ranked (common ground); rank "
        "intervals by resampling base instances (a noise variant moves with its instance).\n";
  std::string scope;
  for (const RankEntry& r : result.ranking) {
    if (r.scope != scope) {
      scope = r.scope;
      md << fmt::format("\n### {}\n\n| rank | tuner | ECDF area | rank 95 % |\n|---|---|---|---|\n", scope);
    }
    if (!r.applicable) {
      md << fmt::format("| n/a | {} | not applicable: ran {} of the scope's problems | |\n", r.tuner, r.problems);
      continue;
    }
    md << fmt::format("| {:.0f} | {} | {:.3f} | [{:.0f}, {:.0f}] |\n", r.rank, r.tuner, r.area, r.rank_lo, r.rank_hi);
  }
  for (const std::string& problem : result.problems) {
    md << "\n## " << problem << "\n\n";
    for (const CompareInstance& inst : result.instances) {
      if (inst.problem != problem) continue;
      const InstanceReference& ref = inst.reference;
      md << fmt::format("- instance {}: dimension {}, J_ref = {:.6g}, J* = {:.10g} ± {:.2g} ({}; confirmed "
                        "by {} of {} methods; finest gradable gap {:.2g}), λ = {:.6g}{}\n",
                        inst.instance, inst.dimension, ref.J_ref, ref.J_star, ref.precision, ref.source,
                        ref.confirmed_by, ref.methods.size(), inst.gap_precision(), inst.setup->lambda.value,
                        inst.noise_sigma > 0 ? fmt::format(", noise σ = {:.3g} rad, rad/s", inst.noise_sigma) : "");
    }
    md << "\n" << Table(result, problem, config);
  }
  md << "\n## What tuning costs the plant\n\nOver every experiment a tuner ran (noise-free traces): "
        "experiments that diverged, the largest constraint error and the largest torque; per "
        "problem the gentlest tuner first. No problem declares a safe region yet.\n\n"
     << CostTable(result)
     << "\nFiles: `runs.csv`, `curves.csv` (per experiment), `experiments.csv.gz` (every experiment: gains, measured and noise-free J), `fixed_budget.csv`, `fixed_target.csv`, "
        "`ecdf.csv` (per problem and pooled per dimension), `ranking.csv`, `reference.csv`, "
        "`beaten_reference.csv`, `ioh/` "
        "(IOHprofiler format for IOHanalyzer); figures `convergence`, `ecdf` (.pdf, .png).\n";
  return md.str();
}

}  // namespace

void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options) {
  const fs::path out = options.out_dir;
  WriteRuns(result, out);
  WriteExperiments(result, out);
  WriteStatistics(result, out);
  WriteIohExport(result, out);
  WriteFileAtomically(out / "config.toml", ToToml(config));
  const std::string figures = options.figures ? DrawFigures("plot_compare.py", out.string()) : "not drawn";
  WriteFileAtomically(out / "SUMMARY.md", Summary(result, config));
  nlohmann::json manifest = NewManifest("compare");
  manifest["tuners"] = result.tuners;
  manifest["problems"] = result.problems;
  nlohmann::json instances = nlohmann::json::array();
  for (const CompareInstance& inst : result.instances) {
    instances.push_back({{"problem", inst.problem}, {"instance", inst.instance},
                         {"J_ref", inst.reference.J_ref}, {"J_star", inst.reference.J_star},
                         {"precision", inst.reference.precision}, {"reference", inst.reference.source},
                         {"lambda", inst.setup->lambda.value}, {"noise_sigma", inst.noise_sigma},
                         {"instance_key", inst.reference.key}});
  }
  manifest["instances"] = instances;
  manifest["reference_version"] = ShippedReferenceVersion();
  manifest["repetitions"] = result.repetitions;
  manifest["budget"] = result.budget;
  manifest["budget_per_gain"] = result.budget_per_gain;
  manifest["threads"] = result.threads;
  manifest["wall_seconds"] = result.wall_seconds;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  // The plotting script has said what it drew; only a failure to draw is repeated here.
  std::cout << fmt::format("  done in {:.1f} s; summary: {}{}\n", result.wall_seconds,
                           (out / "SUMMARY.md").string(),
                           figures == "drawn" || !options.figures ? "" : "; figures " + figures);
  // Last, so the page holds every file above (it prints "report: <path>").
  if (options.figures) {
    const std::string report = WriteHtmlReport(out.string());
    if (report != "written") std::cout << "  report.html: " << report << "\n";
  }
}

}  // namespace tunebench
