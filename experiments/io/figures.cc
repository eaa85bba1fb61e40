#include "experiments/io/figures.h"

#include <cstdlib>
#include <filesystem>

#ifndef TUNEBENCH_SOURCE_DIR
#define TUNEBENCH_SOURCE_DIR "."
#endif

namespace tunebench {

std::string DrawFigures(const std::string& script, const std::string& folder) {
  namespace fs = std::filesystem;
  // The scripts beside the results (run from the repository root), else those of the source
  // tree this program was built from.
  fs::path path = fs::path("notebooks-data") / script;
  if (!fs::exists(path)) path = fs::path(TUNEBENCH_SOURCE_DIR) / "notebooks-data" / script;
  if (!fs::exists(path)) return "not drawn: " + path.string() + " not found";
  // Debian's python3-matplotlib lives under /usr/bin/python3, which a pyenv or venv python3 on
  // PATH may not see.
  std::string python;
  for (const char* candidate : {"/usr/bin/python3", "python3"}) {
    const std::string probe = std::string(candidate) + " -c 'import matplotlib, pandas' 2>/dev/null";
    if (std::system(probe.c_str()) == 0) {
      python = candidate;
      break;
    }
  }
  const std::string command = "python3 " + path.string() + " " + folder;
  if (python.empty()) {
    return "not drawn: matplotlib/pandas are missing — install them with `apt-get install "
           "python3-matplotlib python3-pandas`, then run `" + command + "`";
  }
  const int rc = std::system((python + " " + path.string() + " '" + folder + "'").c_str());
  return rc == 0 ? "drawn" : "the plotting script failed (exit " + std::to_string(rc) + "): rerun `" +
                                 command + "`";
}

}  // namespace tunebench
