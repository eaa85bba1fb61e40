#include "experiments/io/manifest.h"

#include <unistd.h>

#include <chrono>
#include <ctime>

#include <Eigen/Core>
#include <boost/version.hpp>
#include <ceres/version.h>
#include <nlopt.hpp>
#include <tbb/version.h>
#include <fmt/format.h>

#ifndef TUNEBENCH_VERSION
#define TUNEBENCH_VERSION "unknown"
#endif
#include "build_info.h"
#include "lib/core/random.h"  // generated at every build: TUNEBENCH_GIT_COMMIT, TUNEBENCH_GIT_DIRTY
#ifndef TUNEBENCH_BUILD_TYPE
#define TUNEBENCH_BUILD_TYPE "unknown"
#endif

namespace tunebench {

std::string UtcNow() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

nlohmann::json BuildInfo() {
  nlohmann::json j;
  j["tunebench_version"] = TUNEBENCH_VERSION;
  j["git_commit"] = TUNEBENCH_GIT_COMMIT;
  j["git_dirty"] = std::string(TUNEBENCH_GIT_DIRTY) == "1";
  j["build_type"] = TUNEBENCH_BUILD_TYPE;
  j["compiler"] = fmt::format("GCC {}", __VERSION__);
  j["dependencies"] = {
      {"eigen", fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"boost", fmt::format("{}.{}.{}", BOOST_VERSION / 100000, BOOST_VERSION / 100 % 1000,
                            BOOST_VERSION % 100)},
      {"fmt", fmt::format("{}.{}.{}", FMT_VERSION / 10000, FMT_VERSION / 100 % 100, FMT_VERSION % 100)},
      {"ceres", CERES_VERSION_STRING},
      {"tbb", TBB_VERSION_STRING},
  };
  int major = 0, minor = 0, bugfix = 0;
  nlopt::version(major, minor, bugfix);  // the library linked at run time
  j["dependencies"]["nlopt"] = fmt::format("{}.{}.{}", major, minor, bugfix);
  return j;
}

namespace {
// Initialised before main() runs: the command's real start.
const std::string kProcessStart = UtcNow();
}  // namespace

const std::string& ProcessStart() { return kProcessStart; }

nlohmann::json NewManifest(const std::string& command) {
  nlohmann::json j;
  j["command"] = command;
  j["build"] = BuildInfo();
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  j["host"] = host;
  j["started"] = ProcessStart();  // when the command began, not when its result was written
  return j;
}

std::string ManifestChecksum(const nlohmann::json& manifest) {
  nlohmann::json covered = nlohmann::json::object();
  if (manifest.is_object()) {
    for (const std::string& key : kManifestChecksummedFields) {
      if (manifest.contains(key)) covered[key] = manifest[key];
    }
  }
  return fmt::format("{:016x}", Fnv1a64(covered.dump()));
}

void SealManifest(nlohmann::json* manifest) {
  (*manifest)["checksum"] = {{"fnv1a64", ManifestChecksum(*manifest)},
                             {"covers", kManifestChecksummedFields}};
}

std::string ManifestSealProblem(const nlohmann::json& manifest) {
  if (!manifest.is_object() || !manifest.contains("checksum") || !manifest["checksum"].is_object() ||
      !manifest["checksum"].contains("fnv1a64") || !manifest["checksum"]["fnv1a64"].is_string()) {
    return "field 'checksum' is missing or not {\"fnv1a64\": \"16 hex digits\"} (written by an older "
           "tunebench? sweep again to redo it)";
  }
  const std::string recorded = manifest["checksum"]["fnv1a64"].get<std::string>();
  const std::string actual = ManifestChecksum(manifest);
  if (recorded != actual) {
    return fmt::format("its checksum {} is not the recorded {}: its result, identity or file "
                       "checksums were changed after it was written (forged or damaged)",
                       actual, recorded.substr(0, 40));
  }
  return "";
}

}  // namespace tunebench
