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
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/compare_tuners.h"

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

void WriteRuns(const CompareResult& result, const fs::path& out) {
  WriteFileAtomically(out / "curves.csv", [&](std::ostream& s) {
    s << "problem,instance,dimension,tuner,repetition,experiments,best_J,gap,recommended_J,recommended_gap\n";
    for (const CompareRun& run : result.runs) {
      const CompareInstance& inst = result.instances[run.instance];
      for (std::size_t e = 0; e < run.best_clean.size(); ++e) {
        s << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", inst.problem, inst.instance, inst.dimension,
                         run.tuner, run.repetition, e + 1, run.best_clean[e], result.Gap(run, run.best_clean[e]),
                         run.recommended_clean[e], result.Gap(run, run.recommended_clean[e]));
      }
    }
  });
  WriteFileAtomically(out / "runs.csv", [&](std::ostream& s) {
    s << "problem,instance,dimension,tuner,repetition,J0,J_star,experiments,best_J,gap,recommended_J,"
         "recommended_gap,reason,diverged,peak_error,peak_torque,wall_s,experiment_s,start,recommendation,message\n";
    for (const CompareRun& run : result.runs) {
      const CompareInstance& inst = result.instances[run.instance];
      const auto& names = inst.setup->gains.names;
      const double best = run.best_clean.empty() ? INFINITY : run.best_clean.back();
      const double rec = run.recommended_clean.empty() ? INFINITY : run.recommended_clean.back();
      std::string msg = run.message;
      std::replace(msg.begin(), msg.end(), '"', '\'');
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
                       inst.problem, inst.instance, inst.dimension, run.tuner, run.repetition, run.J0,
                       inst.J_star, run.experiments, best, result.Gap(run, best), rec,
                       result.Gap(run, rec), run.reason, run.diverged, run.peak_error,
                       run.peak_torque, run.wall_seconds, run.experiment_seconds,
                       Gains(names, run.rho0), Gains(names, run.recommended), msg);
    }
  });
  WriteFileAtomically(out / "truth.csv", [&](std::ostream& s) {
    s << "problem,instance,dimension,noise_sigma,lambda,J_star_truth,J_star,experiments,from_cache,rho_star,procedure\n";
    for (const CompareInstance& inst : result.instances) {
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},\"{}\"\n", inst.problem, inst.instance, inst.dimension,
                       inst.noise_sigma, inst.setup->lambda.value, inst.truth.J_star, inst.J_star,
                       inst.truth.experiments, inst.truth.from_cache ? 1 : 0,
                       Gains(inst.truth.names, inst.truth.rho_star), inst.truth.procedure);
    }
  });
}

void WriteStatistics(const CompareResult& result, const fs::path& out) {
  std::ostringstream fb, ft, ecdf, rank;
  fb << "problem,tuner,budget,median_gap,q25_gap,q75_gap,median_recommended_gap\n";
  ft << "problem,tuner,target,success_rate,ert,ert_lo95,ert_hi95\n";
  ecdf << "scope,tuner,experiments,fraction\n";
  auto ecdf_rows = [&](const std::string& scope, const TunerStatistics& st) {
    for (std::size_t e = 0; e < st.ecdf.size(); ++e) ecdf << fmt::format("{},{},{},{}\n", scope, st.tuner, e + 1, st.ecdf[e]);
  };
  for (const TunerStatistics& st : result.statistics) {
    for (const auto& b : st.fixed_budget) {
      fb << fmt::format("{},{},{},{},{},{},{}\n", st.problem, st.tuner, b.budget, b.median, b.q25, b.q75, b.rec_median);
    }
    for (const auto& t : st.fixed_target) {
      ft << fmt::format("{},{},{},{},{},{},{}\n", st.problem, st.tuner, t.target, t.success_rate, t.ert, t.ert_lo95, t.ert_hi95);
    }
    ecdf_rows(st.problem, st);
  }
  for (const auto& [scope, st] : result.pooled) ecdf_rows(scope, st);
  rank << "tuner,ecdf_area,rank,rank_lo95,rank_hi95\n";
  for (const RankEntry& r : result.ranking) rank << fmt::format("{},{},{},{},{}\n", r.tuner, r.area, r.rank, r.rank_lo, r.rank_hi);
  WriteFileAtomically(out / "fixed_budget.csv", fb.str());
  WriteFileAtomically(out / "fixed_target.csv", ft.str());
  WriteFileAtomically(out / "ecdf.csv", ecdf.str());
  WriteFileAtomically(out / "ranking.csv", rank.str());
}

// IOHprofiler's format (docs/tuners.md#comparison-protocol): per tuner a folder with one .info
// per problem ("function") and one .dat per (problem, dimension); a block per run with a line at
// every improvement of best-so-far (noise-free J − J*) and at its last experiment.
void WriteIohExport(const CompareResult& result, const fs::path& out) {
  for (const std::string& tuner : result.tuners) {
    for (std::size_t p = 0; p < result.problems.size(); ++p) {
      const std::string& problem = result.problems[p];
      const int id = static_cast<int>(p) + 1;
      std::ostringstream info, dat;
      int dimension = 0;
      std::vector<std::string> entries;
      for (const CompareRun& run : result.runs) {
        const CompareInstance& inst = result.instances[run.instance];
        if (run.tuner != tuner || inst.problem != problem || run.best_clean.empty()) continue;
        dimension = inst.dimension;
        dat << "\"function evaluation\" \"best-so-far f(x)\"\n";
        double last = INFINITY;
        for (std::size_t e = 0; e < run.best_clean.size(); ++e) {
          const double f = run.best_clean[e] - inst.J_star;
          if (f < last || e + 1 == run.best_clean.size()) dat << fmt::format("{} {:.10e}\n", e + 1, f);
          last = std::min(last, f);
        }
        entries.push_back(fmt::format("{}:{}|{:.10e}", inst.instance, run.best_clean.size(), run.best_clean.back() - inst.J_star));
      }
      if (entries.empty()) continue;
      const std::string data = fmt::format("data_f{}_{}/IOHprofiler_f{}_DIM{}.dat", id, problem, id, dimension);
      info << fmt::format("suite = 'tunebench', funcId = {}, funcName = '{}', DIM = {}, maximization = 'F', "
                          "algId = '{}', algInfo = 'noise-free J - J*, evaluations = experiments'\n%\n{}, {}\n",
                          id, problem, dimension, tuner, data, fmt::join(entries, ", "));
      WriteFileAtomically(out / "ioh" / tuner / fmt::format("IOHprofiler_f{}_{}.info", id, problem), info.str());
      WriteFileAtomically(out / "ioh" / tuner / data, dat.str());
    }
  }
}

std::string Table(const CompareResult& result, const std::string& problem, const Config& config) {
  std::ostringstream r;
  r << "| tuner |";
  const std::vector<int> budgets = Budgets(config);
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
                    "instances × {} repetitions, budget {} experiments per run, {:.1f} s on {} "
                    "threads.\n\n",
                    UtcNow(), BuildInfo()["git_commit"].get<std::string>(), result.tuners.size(),
                    result.instances.size(), result.repetitions, result.budget, result.wall_seconds,
                    result.threads)
     << "Every value is noise-free: the best noise-free J of the points a tuner evaluated (and, "
        "in `recommended_*` columns, of the point it would hand over), whatever noise its "
        "experiments carried. Gap = (J − J*)/(J(ρ0) − J*); J* is the cached ground truth "
        "(`truth.csv`) or the best noise-free J of any run if lower. ERT follows COCO: "
        "experiments spent until the target or until the run stopped, over successes.\n\n";
  for (const std::string& n : result.notes) md << "- " << n << "\n";
  if (!result.skipped.empty()) md << "Not run: " << fmt::format("{}", fmt::join(result.skipped, "; ")) << ".\n\n";
  md << "![Convergence per problem](convergence.png)\n\n![Runtime ECDF per dimension](ecdf.png)\n\n"
     << "## Ranking\n\nBy the area under the runtime ECDF over all problems and the 41 targets "
        "10^0 … 10^-8 (log experiments; 1 = every target at once); rank intervals by resampling "
        "problem instances.\n\n| rank | tuner | ECDF area | rank 95 % |\n|---|---|---|---|\n";
  for (const RankEntry& r : result.ranking) {
    md << fmt::format("| {:.0f} | {} | {:.3f} | [{:.0f}, {:.0f}] |\n", r.rank, r.tuner, r.area, r.rank_lo, r.rank_hi);
  }
  for (const std::string& problem : result.problems) {
    md << "\n## " << problem << "\n\n";
    for (const CompareInstance& inst : result.instances) {
      if (inst.problem != problem) continue;
      md << fmt::format("- instance {}: dimension {}, J* = {:.6g} ({}{}), λ = {:.6g}{}\n", inst.instance,
                        inst.dimension, inst.J_star, inst.truth.procedure, inst.truth.from_cache ? ", cached" : "",
                        inst.setup->lambda.value,
                        inst.noise_sigma > 0 ? fmt::format(", noise σ = {:.3g}", inst.noise_sigma) : "");
    }
    md << "\n" << Table(result, problem, config);
  }
  md << "\n## What tuning costs the plant\n\nOver every experiment a tuner ran (noise-free traces): "
        "experiments that diverged, the largest constraint error and the largest torque; per "
        "problem the gentlest tuner first. No problem declares a safe region yet.\n\n"
     << CostTable(result)
     << "\nFiles: `runs.csv`, `curves.csv` (per experiment), `fixed_budget.csv`, `fixed_target.csv`, "
        "`ecdf.csv` (per problem and pooled per dimension), `ranking.csv`, `truth.csv`, `ioh/` "
        "(IOHprofiler format for IOHanalyzer); figures `convergence`, `ecdf` (.pdf, .png).\n";
  return md.str();
}

}  // namespace

void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options) {
  const fs::path out = options.out_dir;
  WriteRuns(result, out);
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
    instances.push_back({{"problem", inst.problem}, {"instance", inst.instance}, {"J_star", inst.J_star},
                         {"lambda", inst.setup->lambda.value}, {"noise_sigma", inst.noise_sigma},
                         {"truth_key", inst.truth.key}});
  }
  manifest["instances"] = instances;
  manifest["repetitions"] = result.repetitions;
  manifest["budget"] = result.budget;
  manifest["threads"] = result.threads;
  manifest["wall_seconds"] = result.wall_seconds;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  std::cout << fmt::format("  done in {:.1f} s; figures: {}; summary: {}\n", result.wall_seconds,
                           figures, (out / "SUMMARY.md").string());
}

}  // namespace tunebench
