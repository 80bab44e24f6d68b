// A per-process temporary directory name, so two test runs on one machine (two clones, or a suite and
// a single test) do not remove each other's files.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace dtppo_test {

inline std::filesystem::path unique_temp_dir(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
}

}  // namespace dtppo_test
