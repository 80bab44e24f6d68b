// The CLI's error contract: one line per error. CLI11's and the libraries' messages can span lines;
// the CLI and the Python module print them through this.
#pragma once

#include <string>

namespace dtppo::cli {

inline std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace dtppo::cli
