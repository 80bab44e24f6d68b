// fw_make_test_blob: a runtime blob with random weights (the reference
// model's random_weights) for a model preset, written as the blob file and as
// the C array + header of `dtppo convert --emit c` (symbol dtppo_policy_blob),
// so firmware images can be built and flown with a real model before a
// trained checkpoint exists.
//
// The fixed-point blob goes through the converter (`--dtype fixed`) with
// calibration inputs from the reference model's random episodes.
//
// PRESET_fixed16 is the same model with every weight matrix int16 (`--weights
// i16`, what the converter picks for trained checkpoints).
//
//   fw_make_test_blob PRESET SEED OUT_DIR    -> OUT_DIR/PRESET_{f32,fixed,fixed16}.{blob,c,h}
//                                               and OUT_DIR/PRESET.safetensors (the checkpoint, for
//                                               `dtppo convert` in the consumer examples' tests)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "../runtime/convert_test_util.h"
#include "convert.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "reference_model.h"

using namespace dtppo;

namespace {

void write_all(const std::string& dir, const std::string& name, const std::vector<std::uint8_t>& blob,
               std::uint32_t arena) {
  const std::string stem = dir + "/" + name;
  formats::write_file_atomic(stem + ".blob", blob.data(), blob.size());
  const auto arr = formats::emit_c_array(blob, "dtppo_policy_blob", name + ".h", arena);
  formats::write_file_atomic(stem + ".c", reinterpret_cast<const std::uint8_t*>(arr.source.data()),
                             arr.source.size());
  formats::write_file_atomic(stem + ".h", reinterpret_cast<const std::uint8_t*>(arr.header.data()),
                             arr.header.size());
  std::printf("%s.{blob,c,h}: %zu blob bytes, %u arena bytes\n", stem.c_str(), blob.size(), arena);
}

formats::Safetensors checkpoint(const formats::ModelConfig& cfg, const reference::Weights& w) {
  return test::reference_checkpoint(cfg, w);
}

// sim.shield's defaults for the CF2X (radius 0.06 m) with the default scan: 16 horizontal rays
// counter-clockwise from +x, then up and down (sim/world_model.cpp).
std::string shield_json(const formats::ModelConfig& cfg) {
  const std::uint32_t n_rays = cfg.obs_dim - DTPPO_OBS_RANGE_SCAN, h = n_rays - 2;
  std::string rays;
  char buf[96];
  for (std::uint32_t k = 0; k < h; ++k) {
    const double a = 2.0 * M_PI * k / h;
    std::snprintf(buf, sizeof buf, "%s[%.17g, %.17g, 0]", k ? ", " : "", std::cos(a), std::sin(a));
    rays += buf;
  }
  rays += ", [0, 0, 1], [0, 0, -1]";
  return "{\"obstacle_margin\": 0.04, \"drone_margin\": 0.08, \"brake_accel\": 2, \"reaction_time\": "
         "0.3333333333333333, \"lag\": 0.2, \"passes\": 16, \"radius\": 0.06, \"range\": 2, \"rays\": [" +
         rays + "]}";
}

formats::CalibData calib(const formats::ModelConfig& cfg, std::uint32_t seed) {
  std::vector<std::vector<reference::StepInput>> eps;
  for (std::uint32_t e = 0; e < 6; ++e)
    eps.push_back(reference::random_episode(cfg, cfg.window + 6, e % 5, seed + e));
  return test::calib_from(cfg, eps);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: fw_make_test_blob PRESET SEED OUT_DIR\n");
    return 2;
  }
  try {
    formats::ModelConfig cfg{};
    if (!formats::config_preset(argv[1], &cfg)) {
      std::fprintf(stderr, "fw_make_test_blob: unknown preset %s\n", argv[1]);
      return 2;
    }
    const auto w = reference::random_weights(cfg, static_cast<std::uint32_t>(std::atoi(argv[2])));
    formats::BlobContents bc;
    bc.config = cfg;
    bc.bundle = formats::BlobBundle{1u, 48000u, 0.25f, 1.0f, DTPPO_ACTION_MAPPING_VELOCITY_AVIARY};
    bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&cfg));
    formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
      const auto& v = w.at(s.name);
      bc.tensors[s.name] = std::vector<float>(v.begin(), v.end());
    });
    const auto blob = formats::write_blob(bc);
    const std::string dir = argv[3];
    formats::write_safetensors(dir + "/" + argv[1] + ".safetensors", checkpoint(cfg, w));
    write_all(dir, std::string(argv[1]) + "_f32", blob, bc.arena_bytes);
    const formats::CalibData cd = calib(cfg, 500);
    formats::ConvertOptions o;
    o.dtype = "fixed";
    o.calib = &cd;
    const formats::ConvertResult r = formats::convert_checkpoint(checkpoint(cfg, w), o);
    write_all(dir, std::string(argv[1]) + "_fixed", r.blob,
              static_cast<std::uint32_t>(dtppo_rt_arena_bytes_fixed(&cfg)));
    // The same fixed-point model trained behind the range shield (sim.shield defaults, 16 horizontal
    // rays + up + down): the firmware runs the blob's shield after every step.
    formats::Safetensors shielded = checkpoint(cfg, w);
    shielded.metadata[formats::kMetaShield] = shield_json(cfg);
    const formats::ConvertResult rs = formats::convert_checkpoint(shielded, o);
    write_all(dir, std::string(argv[1]) + "_fixed_shield", rs.blob,
              static_cast<std::uint32_t>(dtppo_rt_arena_bytes_fixed(&cfg)));
    o.weights = "i16";
    const formats::ConvertResult r16 = formats::convert_checkpoint(checkpoint(cfg, w), o);
    write_all(dir, std::string(argv[1]) + "_fixed16", r16.blob,
              static_cast<std::uint32_t>(dtppo_rt_arena_bytes_fixed(&cfg)));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fw_make_test_blob: %s\n", e.what());
    return 1;
  }
  return 0;
}
