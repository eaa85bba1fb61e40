// `tunebench report DIR`: rebuilds a study folder's report.html (notebooks-data/report.py) —
// the page compare, merge (a sweep) and reproduce write beside their results.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "experiments/commands/commands.h"
#include "experiments/config/config.h"
#include "experiments/io/figures.h"

namespace tunebench {

void RegisterReportCommand(CLI::App& app, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "report", "Rebuild a compare, sweep or reproduction folder's report.html: one self-contained "
                "page (tables, inline SVG figures, set-up, versions) for a browser or a printer.");
  cmd->add_option("DIR", *dir, "a folder written by compare, merge (a sweep) or reproduce")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->callback([=] {
    const std::string result = WriteHtmlReport(*dir);
    if (result == "written") {
      *exit_code = kExitOk;
      return;
    }
    // report.py has said on stderr what is wrong with the folder (not a study folder, a link
    // in place of report.html); this names what to do.
    std::cerr << "tunebench report: report.html " << result << "\n";
    *exit_code = result.find("not found") != std::string::npos ||
                         result.find("missing") != std::string::npos
                     ? kExitRunFailed
                     : kExitBadInput;
  });
}

}  // namespace tunebench
