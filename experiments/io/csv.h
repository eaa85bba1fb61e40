// CSV cells as RFC 4180 has them, for every table the program writes.
#pragma once

#include <string>

namespace tunebench {

// `text` as one CSV field: quoted (with quotes doubled) when it holds a comma, a quote or a line
// break — a gain name from a URDF, a study's axis value — else as it is.
inline std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

}  // namespace tunebench
