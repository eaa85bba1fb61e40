// What a result needs to be reproduced: the program's version and build, the dependencies'
// versions, the host and the times. Written beside every result as JSON.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tunebench {

// Build facts: tunebench version, git commit (and whether the tree was dirty at configure
// time), build type, compiler, Eigen, Boost, fmt, Ceres, NLopt and oneTBB versions.
nlohmann::json BuildInfo();

// When this process started (UTC, ISO 8601): every manifest's "started".
const std::string& ProcessStart();

// BuildInfo() plus host name and the process start as "started"; callers add "finished".
nlohmann::json NewManifest(const std::string& command);

// Current UTC time, ISO 8601.
std::string UtcNow();

// The fields of a run manifest that merge, rerun and a resumed sweep read (identity, result and
// the data files' checksums), covered by its "checksum" entry.
inline const std::vector<std::string> kManifestChecksummedFields = {
    "run_id", "status", "tuner", "controller", "gain_names", "lambda", "axes", "result", "files"};

// 16 hex digits of FNV-1a over the canonical JSON text of the manifest's checksummed fields
// (those present): a forged result.best_J, a renamed gain or a changed file checksum no longer
// matches.
std::string ManifestChecksum(const nlohmann::json& manifest);
// Sets manifest["checksum"] = {"fnv1a64": ManifestChecksum(manifest), "covers": [...]}.
void SealManifest(nlohmann::json* manifest);
// "" when manifest["checksum"] is present and matches; else what is wrong.
std::string ManifestSealProblem(const nlohmann::json& manifest);

}  // namespace tunebench
