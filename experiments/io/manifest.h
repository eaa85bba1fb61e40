// What a result needs to be reproduced: the program's version and build, the dependencies'
// versions, the host and the times. Written beside every result as JSON.
#pragma once

#include <string>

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

}  // namespace tunebench
