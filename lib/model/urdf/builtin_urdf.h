// The table of built-in URDF files that the build generates from lib/model/urdf/*.urdf
// (lib/CMakeLists.txt writes generated/builtin_urdf.cc). Read them through BuiltinUrdf() in
// lib/model/kdl_manipulator.h.
#pragma once

#include <span>
#include <string_view>

namespace tunebench::internal {

struct BuiltinUrdfFile {
  std::string_view name;  // file name without ".urdf"
  std::string_view text;  // the file's contents
};

// Sorted by name.
std::span<const BuiltinUrdfFile> BuiltinUrdfFiles();

}  // namespace tunebench::internal
