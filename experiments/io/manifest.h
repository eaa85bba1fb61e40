// What a result needs to be reproduced: the program's version and build, the dependencies'
// versions, the host and the times. Written beside every result as JSON.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace tunebench {

// Build facts: tunebench version, git commit (and whether the tree was dirty at configure
// time), build type, compiler, Eigen, Boost, fmt, Ceres, NLopt and oneTBB versions.
nlohmann::json BuildInfo();

// BuildInfo() plus host name and the current UTC time as "started".
nlohmann::json NewManifest(const std::string& command);

// Current UTC time, ISO 8601.
std::string UtcNow();

}  // namespace tunebench
