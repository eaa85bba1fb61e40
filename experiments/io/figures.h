// Figures are drawn by Python scripts in notebooks-data/ from the CSVs a command wrote, so users
// can rerun and restyle them; the commands call the same scripts.
#pragma once

#include <string>

namespace tunebench {

// Runs `python3 notebooks-data/<script> <folder>` with an interpreter that has matplotlib and
// pandas. Returns "drawn", or why not (with the command that installs what is missing).
std::string DrawFigures(const std::string& script, const std::string& folder);

}  // namespace tunebench
