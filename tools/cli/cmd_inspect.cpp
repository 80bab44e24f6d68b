// `dtppo inspect`: print what a blob or checkpoint holds: config, tensors, sizes, arena
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>

#include "command.h"
#include "convert.h"

namespace dtppo::cli {

namespace {

int run_inspect(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw UsageError(path + ": cannot open");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() >= 4 && bytes[0] == 'D' && bytes[1] == 'T' && bytes[2] == 'P' && bytes[3] == 'B') {
    try {
      std::cout << formats::describe_blob(bytes.data(), bytes.size());
    } catch (const std::runtime_error& e) {
      throw UsageError(path + ": " + e.what());
    }
    return kExitOk;
  }
  formats::Safetensors ck;
  try {
    ck = formats::parse_safetensors(bytes.data(), bytes.size(), path);
  } catch (const std::runtime_error& e) {
    throw UsageError(path + ": neither a DTPB blob nor a safetensors file (" + e.what() + ")");
  }
  std::cout << formats::describe_checkpoint(ck);
  return kExitOk;
}

}  // namespace

void add_inspect_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("inspect", "print what a blob or checkpoint holds: config, tensors, sizes, arena");
  auto path = std::make_shared<std::string>();  // outlives parsing: the runner reads it
  cmd->add_option("file", *path, "a runtime blob (DTPB) or a safetensors checkpoint")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->callback([&run, path] { run = [path] { return run_inspect(*path); }; });
}

}  // namespace dtppo::cli
