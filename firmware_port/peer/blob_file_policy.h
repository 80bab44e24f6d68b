// A blob file flown in process by the runtime on the host: the file's bytes in 16-byte-aligned storage,
// an arena of the size the blob asks for, and the RuntimePolicy over them. fw_peer's reference policy
// and `dtppo hil --compare` load their --blob this way. Host only: heap and stdio.
#pragma once

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/primitives.h"
#include "dtppo/fw/runtime_policy.h"

namespace dtppo::fw {

struct BlobFilePolicy {
  static constexpr int kUnreadable = -1;  // open(): the file cannot be read
  std::vector<unsigned char> blob_store, arena_store;
  RuntimePolicy rt;

  BlobFilePolicy() = default;
  BlobFilePolicy(const BlobFilePolicy&) = delete;  // rt points into the stores
  BlobFilePolicy& operator=(const BlobFilePolicy&) = delete;

  // 0; kUnreadable; or the dtppo_rt error code (dtppo_rt_strerror) of dtppo_rt_arena_size or of init.
  int open(const std::string& path) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return kUnreadable;
    std::vector<unsigned char> bytes;
    unsigned char chunk[4096];
    size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof chunk, f)) > 0) bytes.insert(bytes.end(), chunk, chunk + n);
    std::fclose(f);
    blob_store.resize(bytes.size() + 16);
    unsigned char* b = formats::align_ptr(blob_store.data(), 16);
    std::memcpy(b, bytes.data(), bytes.size());
    size_t need = 0;
    int rc = dtppo_rt_arena_size(b, bytes.size(), &need);
    if (rc != 0) return rc;
    arena_store.resize(need + 16);
    unsigned char* a = formats::align_ptr(arena_store.data(), 16);
    return rt.init(b, bytes.size(), a, need);
  }
};

}  // namespace dtppo::fw
