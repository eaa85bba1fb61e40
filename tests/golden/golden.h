// Reads tests/golden/values.json, the one file of pinned numbers (see its "about" and each
// value's "how"), for the GoogleTest files; tests/cli_test.sh reads the same file with python3.
//
//   const nlohmann::json& g = golden::Values();
//   golden::ExpectRel(computed, g.at("canonical").at("lambda").at("value"), golden::RelTol(), "λ");
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace tunebench::golden {

// The repository root, from this header's own path (CMake compiles with absolute paths).
inline std::filesystem::path SourceDir() {
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path();
}

inline const nlohmann::json& Values() {
  static const nlohmann::json values = [] {
    const std::filesystem::path path = SourceDir() / "tests" / "golden" / "values.json";
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read the golden values " + path.string());
    return nlohmann::json::parse(in);
  }();
  return values;
}

// The relative tolerance of every pin (1e-9): loose enough for a reordered sum or a faster
// inner loop (which must stay within ~1e-13), tight enough that J × 1.001 fails by 10⁶×.
inline double RelTol() { return Values().at("rel_tol").get<double>(); }

inline std::string Full(double x) {
  std::ostringstream s;
  s << std::setprecision(17) << x;
  return s.str();
}

// |computed − golden| ≤ rel · |golden|, with both numbers in full in the message.
inline void ExpectRel(double computed, double golden, double rel, const std::string& what) {
  EXPECT_LE(std::abs(computed - golden), rel * std::abs(golden))
      << what << ": computed " << Full(computed) << ", golden " << Full(golden) << " (relative "
      << std::abs(computed - golden) / std::abs(golden) << ", tolerance " << rel << ")";
}

inline void ExpectRel(double computed, const nlohmann::json& golden, double rel, const std::string& what) {
  ExpectRel(computed, golden.get<double>(), rel, what);
}

}  // namespace tunebench::golden
