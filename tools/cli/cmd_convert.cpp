// `dtppo convert`: turn a checkpoint into a runtime blob (f32) or a C array for firmware
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>

#include "command.h"
#include "convert.h"
#include "dtppo/formats/host/blob_writer.h"
#include "file_guard.h"

namespace dtppo::cli {

namespace {

struct ConvertArgs {
  std::string input, output, dtype = "f32", calib, emit = "blob", name = "dtppo_policy_blob",
                             weights = "auto";
  double budget = 0.01;
  bool allow_over_budget = false;
};

// The C header written next to the .c file of --emit c.
std::string header_path(const std::string& out) {
  const auto dot = out.find_last_of('.');
  const auto slash = out.find_last_of('/');
  return (dot == std::string::npos || (slash != std::string::npos && dot < slash + 1) ? out
                                                                                      : out.substr(0, dot)) +
         ".h";
}

std::string base_name(const std::string& p) {
  const auto s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

int run_convert(const ConvertArgs& a) {
  if (!(std::isfinite(a.budget) && a.budget > 0 && a.budget <= 2))
    throw UsageError("--budget must be a max action error in (0, 2], got " + std::to_string(a.budget));
  if (a.dtype == "f32" && a.allow_over_budget)
    throw UsageError("--allow-over-budget is only used with --dtype fixed");
  refuse_overwriting_input("--output", a.output, {a.input, a.calib});
  if (a.emit == "c")
    refuse_overwriting_input("--output (its header)", header_path(a.output), {a.input, a.calib});
  formats::Safetensors ck;
  try {
    ck = formats::read_safetensors(a.input);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  if (!ck.has_checksum)
    std::cerr << "dtppo convert: warning: " << a.input
              << " has no checksum (an older checkpoint): not verified\n";
  if (a.dtype == "f32" && !a.calib.empty()) throw UsageError("--calib is only used with --dtype fixed");
  formats::ConvertOptions opt;
  opt.dtype = a.dtype;
  opt.calib_path = a.calib;
  opt.weights = a.weights;
  opt.weight_budget = a.budget;
  opt.allow_over_budget = a.allow_over_budget;
  formats::ConvertResult r;
  try {
    r = formats::convert_checkpoint(ck, opt);
  } catch (const std::runtime_error& e) {
    throw UsageError(a.input + ": " + e.what());
  }
  if (a.emit == "blob") {
    formats::write_file_atomic(a.output, r.blob.data(), r.blob.size());
  } else {
    const std::string header = header_path(a.output);
    const auto arr = [&] {
      try {
        return formats::emit_c_array(r.blob, a.name, base_name(header),
                                     formats::load_u32(r.blob.data() + 32));
      } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
      }
    }();
    formats::write_file_atomic(a.output, reinterpret_cast<const std::uint8_t*>(arr.source.data()),
                               arr.source.size());
    formats::write_file_atomic(header, reinterpret_cast<const std::uint8_t*>(arr.header.data()),
                               arr.header.size());
    std::cerr << "dtppo convert: wrote " << a.output << " and " << header << "\n";
  }
  std::cerr << "dtppo convert: " << a.output << ": " << r.blob.size() << " bytes, "
            << formats::encoder_name(r.config.encoder) << "/"
            << formats::temporal_mode_name(r.config.temporal_mode) << ", arena "
            << formats::load_u32(r.blob.data() + 32) << " bytes";
  if (!r.ignored.empty())
    std::cerr << ", ignored " << r.ignored.size() << " checkpoint tensors (critic/pred/opt)";
  std::cerr << "\n";
  if (!r.report.empty()) std::cerr << r.report;
  return kExitOk;
}

}  // namespace

void add_convert_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand(
      "convert", "turn a checkpoint into a runtime blob (f32 or fixed point) or a C array for firmware");
  auto a = std::make_shared<ConvertArgs>();  // outlives parsing: the runner reads it
  cmd->add_option("checkpoint", a->input, "trainer checkpoint (safetensors with \"model\" metadata)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "output file: the blob, or the .c file with --emit c")
      ->required();
  cmd->add_option("--dtype", a->dtype,
                  "numerics of the blob: f32 | fixed (int8/int16 weights, int16 activations, int32 residual "
                  "streams; needs --calib)")
      ->check(CLI::IsMember({"f32", "fixed"}));
  cmd->add_option("--weights", a->weights,
                  "fixed point weight matrices: auto (int8, int16 for the ones whose int8 rounding moves the "
                  "calibration actions most while the max action error exceeds 0.01) | i8 | i16")
      ->check(CLI::IsMember({"auto", "i8", "i16"}));
  cmd->add_option("--calib", a->calib,
                  "recorded decision inputs for fixed-point calibration (safetensors: obs, rel, prev_action, "
                  "prev_reward, exists, episode_start; docs/RUNTIME.md)");
  cmd->add_option(
         "--budget", a->budget,
         "fixed point: the max action error (on the calibration inputs, against float32) the blob may "
         "have; a blob beyond it is not written")
      ->capture_default_str();
  cmd->add_flag("--allow-over-budget", a->allow_over_budget,
                "fixed point: write the blob even when its measured action error exceeds --budget or its "
                "error statistics are not finite");
  cmd->add_option("--emit", a->emit, "blob | c (an alignas(16) C array + header next to it)")
      ->check(CLI::IsMember({"blob", "c"}));
  cmd->add_option("--name", a->name, "C symbol of the array (--emit c)");
  cmd->callback([&run, a] { run = [a] { return run_convert(*a); }; });
}

}  // namespace dtppo::cli
