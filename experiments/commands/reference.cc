// `tunebench reference build | fold | show`: the suite's certified references
// (experiments/suite/reference.h) — made, extended by points that beat them, listed.
#include <algorithm>
#include <atomic>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "experiments/commands/commands.h"
#include "experiments/io/atomic_file.h"
#include "experiments/setup/threads.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/reference.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
constexpr std::size_t kMaxReferenceFileBytes = 64u << 20;

std::vector<InstanceReference> ReadFile(const std::string& path, std::string* version,
                                        ReferenceCampaignOptions* campaign = nullptr) {
  std::string text, error;
  if (!ReadInputFile(path, kMaxReferenceFileBytes, &text, &error)) throw ConfigError(error);
  try {
    return ReadReferenceFile(text, version, campaign);
  } catch (const std::exception& e) {
    throw ConfigError(fmt::format("reference file '{}' is unusable: {}", path, e.what()));
  }
}

// The noise-free set-up of a base problem's instance, with the problem's λ.
StudySetup InstanceSetup(const std::string& problem, int instance) {
  const BenchmarkProblem& p = FindProblem(problem);
  if (p.base != p.name) {
    throw ConfigError(fmt::format("problem '{}' is a noisy variant: references belong to its base '{}'",
                                  problem, p.base));
  }
  return BuildSetup(InstanceConfig(p, instance));
}

void CheckVersion(const std::string& version) {
  if (version.empty() || version.size() > 32 ||
      version.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789.-") != std::string::npos) {
    throw ConfigError(fmt::format("--version = \"{}\" is invalid: expected 1 … 32 of a-z, 0-9, '.', '-'", version));
  }
}

// An earlier entry of the same instance under another key is kept (with this build's key) only
// when the instance is provably unchanged: J at ρ0, the design's median and J at ρ* and at every
// method's point come out bit for bit (the key's text form changed, not the instance).
bool SameInstanceUnderNewKey(const StudySetup& setup, const InstanceReference& old, std::string* why) {
  const auto same = [&](const char* what, double now, double then) {
    if (now == then) return true;
    *why = fmt::format("{}: {} now, {} in the kept file", what, now, then);
    return false;
  };
  if (!same("J(ρ0)", setup.CleanJ(setup.gains.initial), old.J_rho0) ||
      !same("J_design", ReferenceLevel(setup, 1), old.J_design) ||
      !same("J(ρ*)", setup.CleanJ(old.rho_star), old.J_star)) {
    return false;
  }
  for (const ReferenceMethod& m : old.methods) {
    if (!same(m.name.c_str(), setup.CleanJ(m.rho), m.J)) return false;
  }
  return true;
}

struct BuildJob {
  std::string problem;
  int instance;
};

// One instance of `reference build`: kept from the earlier file (by key, or re-keyed when
// `rekey` and the instance is unchanged), else a new campaign.
InstanceReference BuildOrKeep(const BuildJob& job, const std::vector<InstanceReference>& kept,
                              bool rekey, const ReferenceCampaignOptions& campaign, std::string* note) {
  const StudySetup setup = InstanceSetup(job.problem, job.instance);
  const std::string key = InstanceKey(setup.config);
  for (const InstanceReference& r : kept) {  // the key is the instance: a renamed problem keeps it
    if (r.instance == job.instance && r.key == key) {
      InstanceReference entry = r;
      entry.problem = job.problem;
      return entry;
    }
  }
  for (const InstanceReference& r : kept) {
    std::string why;
    if (!rekey || r.problem != job.problem || r.instance != job.instance) continue;
    if (SameInstanceUnderNewKey(setup, r, &why)) {
      InstanceReference entry = r;
      entry.key = key;
      *note = fmt::format(" (kept, re-keyed {} → {}: every stored J reproduced bit for bit)", r.key, key);
      return entry;
    }
    *note = fmt::format(" (the kept entry under key {} is not this instance: {})", r.key, why);
  }
  InstanceReference entry = ComputeReference(setup, campaign, 1);
  entry.problem = job.problem;
  entry.instance = job.instance;
  return entry;
}

// What `reference build` is asked for.
struct BuildRequest {
  std::vector<std::string> problems;
  std::string instances = "1-15";
  std::string version, out, keep;
  bool rekey = false;
  int threads = 0;
  ReferenceCampaignOptions campaign;
};

// The problems named, or by default every noise-free (base) problem.
std::vector<std::string> BuildProblems(const std::vector<std::string>& named) {
  std::vector<std::string> names = named;
  if (names.empty()) {
    for (const BenchmarkProblem& p : BenchmarkProblems()) {
      if (p.base == p.name) names.push_back(p.name);
    }
  }
  return names;
}

std::vector<BuildJob> BuildJobs(const std::vector<std::string>& names, const std::vector<int>& instances) {
  std::vector<BuildJob> jobs;
  for (const std::string& name : names) {
    InstanceSetup(name, instances.front());  // names checked before any work
    for (int i : instances) jobs.push_back({name, i});
  }
  return jobs;
}

// Every job, one instance per worker, each reported as it ends. Every instance is tried; when
// any fails, ConfigError after all of them, and the file is not written.
std::vector<InstanceReference> BuildEntries(const std::vector<BuildJob>& jobs,
                                            const std::vector<InstanceReference>& kept,
                                            const BuildRequest& request) {
  std::vector<InstanceReference> entries(jobs.size());
  const int workers = ResolveThreads(request.threads, "reference build");
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(workers));
  std::mutex print;
  std::atomic<int> done{0};
  std::vector<std::string> failed(jobs.size());
  tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t k) {
    try {
      std::string note;
      entries[k] = BuildOrKeep(jobs[k], kept, request.rekey, request.campaign, &note);
      const std::lock_guard<std::mutex> lock(print);
      std::cout << fmt::format("[{}/{}] {} instance {}: J_ref = {:.6g}, J* = {:.10g} ± {:.2g} "
                               "(confirmed by {} of {} methods, {} experiments){}\n",
                               ++done, jobs.size(), jobs[k].problem, jobs[k].instance, entries[k].J_ref,
                               entries[k].J_star, entries[k].precision, entries[k].confirmed_by,
                               entries[k].methods.size(), entries[k].experiments, note)
                << std::flush;
    } catch (const std::exception& e) {
      failed[k] = fmt::format("{} instance {}: {}", jobs[k].problem, jobs[k].instance, e.what());
      const std::lock_guard<std::mutex> lock(print);
      std::cerr << "tunebench: " << failed[k] << "\n";
    }
  });
  const auto bad = std::count_if(failed.begin(), failed.end(), [](const std::string& f) { return !f.empty(); });
  if (bad > 0) {
    throw ConfigError(fmt::format("reference build: {} of {} instances failed (listed above); {} was not written",
                                  bad, jobs.size(), request.out));
  }
  return entries;
}

// The kept file's other entries carry over: a build of new problems extends the reference.
void CarryOverKept(const std::vector<InstanceReference>& kept, const std::vector<BuildJob>& jobs,
                   std::vector<InstanceReference>* entries) {
  for (const InstanceReference& r : kept) {
    const bool built = std::any_of(jobs.begin(), jobs.end(), [&](const BuildJob& j) {
      return j.problem == r.problem && j.instance == r.instance;
    });
    if (!built) entries->push_back(r);
  }
}

void RunBuild(const BuildRequest& request) {
  CheckVersion(request.version);
  CheckOutputFile(request.out);
  const std::vector<std::string> names = BuildProblems(request.problems);
  const std::vector<int> list = ParseInstances(request.instances);
  std::vector<InstanceReference> kept;
  if (!request.keep.empty()) {
    std::string old_version;
    kept = ReadFile(request.keep, &old_version);
  }
  const std::vector<BuildJob> jobs = BuildJobs(names, list);
  std::vector<InstanceReference> entries = BuildEntries(jobs, kept, request);
  CarryOverKept(kept, jobs, &entries);
  WriteFileAtomically(request.out, ReferenceFileText(request.version, entries, request.campaign));
  std::cout << fmt::format("wrote {} ({} entries, version {}); ship it as "
                           "experiments/suite/reference/suite-reference.json and rebuild\n",
                           request.out, entries.size(), request.version);
}

void RegisterBuild(CLI::App& parent, int* exit_code) {
  auto request = std::make_shared<BuildRequest>();
  CLI::App* cmd = parent.add_subcommand(
      "build", "Run the reference campaign (J_ref design; grid or multi-start BOBYQA, DIRECT-L, "
               "IPOP-CMA-ES, each polished by BOBYQA) on base problems' instances, one instance "
               "per core, and write a reference file.");
  cmd->add_option("--problems", request->problems, "base problems (default: every noise-free problem)")->delimiter(',');
  cmd->add_option("--instances", request->instances, "instances, e.g. 1-15")->capture_default_str();
  cmd->add_option("--version", request->version, "the new reference version, e.g. v2")->required();
  cmd->add_option("--out", request->out, "the reference file to write")->required();
  cmd->add_option("--keep", request->keep, "an earlier reference file: its entries whose instance (number and "
                                           "key) still matches are kept, not recomputed, and its entries of "
                                           "other problems or instances are carried over");
  cmd->add_flag("--rekey", request->rekey, "with --keep: also keep an entry of the same problem and instance "
                                           "under another key when every J it stores reproduces bit for bit "
                                           "(the key's form changed, the instance did not); it gets the new key");
  cmd->add_option("--threads", request->threads, "worker threads (0: all cores)")->check(CLI::Range(0, 1024));
  ReferenceCampaignOptions& campaign = request->campaign;
  cmd->add_option("--direct-budget-per-gain", campaign.direct_budget_per_gain, "DIRECT-L's experiments per gain")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--cmaes-budget-per-gain", campaign.cmaes_budget_per_gain, "IPOP-CMA-ES's experiments per gain")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--polish-budget-per-gain", campaign.polish_budget_per_gain, "each polish's experiments per gain")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--grid-points", campaign.grid_points, "2-D: the log grid's points per axis")
      ->check(CLI::Range(3, 2000))->capture_default_str();
  cmd->callback([request, exit_code] {
    RunBuild(*request);
    *exit_code = kExitOk;
  });
}

// "kp=5.3;kd=1.02" → values in the names' order.
GainVector ParseGains(const std::string& text, const std::vector<std::string>& names) {
  GainVector rho(static_cast<Eigen::Index>(names.size()));
  std::stringstream items(text);
  std::size_t i = 0;
  for (std::string item; std::getline(items, item, ';'); ++i) {
    const auto eq = item.find('=');
    if (i >= names.size() || eq == std::string::npos || item.substr(0, eq) != names[i]) {
      throw std::runtime_error(fmt::format("gains \"{}\" do not name [{}] in order", text, fmt::join(names, ", ")));
    }
    std::size_t used = 0;
    const std::string number = item.substr(eq + 1);
    rho[static_cast<Eigen::Index>(i)] = std::stod(number, &used);
    if (used != number.size() || !std::isfinite(rho[static_cast<Eigen::Index>(i)])) {
      throw std::runtime_error(fmt::format("gain value \"{}\" is not a finite number", number));
    }
  }
  if (i != names.size()) throw std::runtime_error(fmt::format("gains \"{}\" are not {} values", text, names.size()));
  return rho;
}

void RegisterFold(CLI::App& parent, int* exit_code) {
  auto reference = std::make_shared<std::string>();
  auto compare_dirs = std::make_shared<std::vector<std::string>>();
  auto version = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  CLI::App* cmd = parent.add_subcommand(
      "fold", "Fold the points of compare studies that beat the reference (their "
              "beaten_reference.csv) into a new reference version: each point is re-evaluated "
              "noise-free, polished by BOBYQA and added as a method of its instance.");
  cmd->add_option("--reference", *reference, "the reference file to start from")->required();
  cmd->add_option("--compare", *compare_dirs, "compare output folders")->required()->delimiter(',');
  cmd->add_option("--version", *version, "the new reference version")->required();
  cmd->add_option("--out", *out, "the reference file to write")->required();
  cmd->callback([=] {
    CheckVersion(*version);
    CheckOutputFile(*out);
    std::string old_version;
    ReferenceCampaignOptions campaign;  // the file's own: its methods were polished with it
    std::vector<InstanceReference> entries = ReadFile(*reference, &old_version, &campaign);
    int folded = 0;
    for (const std::string& dir : *compare_dirs) {
      const std::string path = (fs::path(dir) / "beaten_reference.csv").string();
      std::string text, error;
      if (!ReadInputFile(path, kMaxReferenceFileBytes, &text, &error)) throw ConfigError(error);
      std::stringstream lines(text);
      std::string line;
      std::getline(lines, line);
      if (line != "problem,instance,tuner,repetition,J,J_star,precision,rho") {
        throw ConfigError(fmt::format("'{}' has the header \"{}\", not a compare study's", path, line));
      }
      for (int row = 2; std::getline(lines, line); ++row) {
        try {
          std::vector<std::string> f;
          std::stringstream cells(line);
          for (std::string c; std::getline(cells, c, ',');) f.push_back(c);
          if (f.size() != 8) throw std::runtime_error("expected 8 comma-separated fields");
          const int instance = std::stoi(f[1]);
          auto it = std::find_if(entries.begin(), entries.end(), [&](const InstanceReference& r) {
            return r.problem == f[0] && r.instance == instance;
          });
          if (it == entries.end()) throw std::runtime_error(fmt::format("{} instance {} is not in the reference", f[0], instance));
          const StudySetup setup = InstanceSetup(f[0], instance);
          if (InstanceKey(setup.config) != it->key) throw std::runtime_error("the instance's key is not the reference's");
          const GainVector rho = setup.gains.box.Project(ParseGains(f[7], it->names));
          // The point, re-evaluated here and polished like every method's best of the campaign.
          const ReferenceMethod m = PolishedMethod(
              setup, fmt::format("folded: {} repetition {} ({})", f[2], f[3], dir), rho, campaign);
          it->methods.push_back(m);
          it->experiments += m.experiments;
          ++folded;
          std::cout << fmt::format("{} instance {}: the point polishes to J = {:.10g} (the study "
                                   "reported {}; J* was {:.10g})\n",
                                   f[0], instance, it->methods.back().J, f[4], it->J_star);
        } catch (const std::exception& e) {
          throw ConfigError(fmt::format("'{}' line {}: {}", path, row, e.what()));
        }
      }
    }
    for (InstanceReference& r : entries) SettleReference(&r);  // J*, ρ*, precision with the new methods
    WriteFileAtomically(*out, ReferenceFileText(*version, entries, campaign));
    std::cout << fmt::format("folded {} point(s); wrote {} (version {})\n", folded, *out, *version);
    *exit_code = kExitOk;
  });
}

void RegisterShow(CLI::App& parent, int* exit_code) {
  CLI::App* cmd = parent.add_subcommand("show", "List the shipped reference: per instance J_ref, J*, "
                                                "its precision and ρ*.");
  cmd->callback([exit_code] {
    std::cout << fmt::format("shipped reference {}: {} entries\n", ShippedReferenceVersion(), ShippedReferences().size());
    for (const InstanceReference& r : ShippedReferences()) {
      std::cout << fmt::format("{:16s} {:3d}  J_ref = {:<12.6g} J* = {:<16.10g} ± {:<8.2g} ρ* = [{:.5g}]  key {}\n",
                               r.problem, r.instance, r.J_ref, r.J_star, r.precision,
                               fmt::join(r.rho_star, ", "), r.key);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace

void RegisterReferenceCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("reference", "The suite's certified references (J_ref, J*, "
                                                  "precision): build, fold, show.");
  cmd->require_subcommand(1);
  RegisterBuild(*cmd, exit_code);
  RegisterFold(*cmd, exit_code);
  RegisterShow(*cmd, exit_code);
}

}  // namespace tunebench
