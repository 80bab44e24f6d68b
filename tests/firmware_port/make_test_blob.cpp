// fw_make_test_blob: a runtime blob with random weights (the reference
// model's random_weights) for a model preset, written as the blob file and as
// the C array + header of `dtppo convert --emit c` (symbol dtppo_policy_blob),
// so firmware images can be built and flown with a real model before a
// trained checkpoint exists.
//
//   fw_make_test_blob PRESET SEED OUT_DIR    -> OUT_DIR/PRESET_f32.{blob,c,h}
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "convert.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "reference_model.h"

using namespace dtppo;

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
    bc.bundle = formats::BlobBundle{1u, 48000u, 0.25f, 1.0f};
    bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&cfg));
    formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
      const auto& v = w.at(s.name);
      bc.tensors[s.name] = std::vector<float>(v.begin(), v.end());
    });
    const auto blob = formats::write_blob(bc);
    const std::string stem = std::string(argv[3]) + "/" + argv[1] + "_f32";
    formats::write_file_atomic(stem + ".blob", blob.data(), blob.size());
    const auto arr =
        formats::emit_c_array(blob, "dtppo_policy_blob", std::string(argv[1]) + "_f32.h", bc.arena_bytes);
    formats::write_file_atomic(stem + ".c", reinterpret_cast<const std::uint8_t*>(arr.source.data()),
                               arr.source.size());
    formats::write_file_atomic(stem + ".h", reinterpret_cast<const std::uint8_t*>(arr.header.data()),
                               arr.header.size());
    std::printf("%s.{blob,c,h}: %zu blob bytes, %u arena bytes\n", stem.c_str(), blob.size(), bc.arena_bytes);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fw_make_test_blob: %s\n", e.what());
    return 1;
  }
  return 0;
}
