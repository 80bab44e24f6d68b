// A per-process temporary directory name, so two test runs on one machine (two clones, or a suite and
// a single test) do not remove each other's files.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace dtppo_test {

inline std::filesystem::path unique_temp_dir(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
}

// unique_temp_dir(name), emptied, holding one file (a test's config).
inline std::string fresh_dir_with_file(const std::string& name, const std::string& file,
                                       const std::string& text) {
  const std::filesystem::path dir = unique_temp_dir(name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / file) << text;
  return dir.string();
}

}  // namespace dtppo_test
