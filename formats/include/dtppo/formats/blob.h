/* The runtime blob (formats/SPEC.md): a freestanding, in-place, validating
 * reader. No heap, no exceptions, no copies: the blob may live in flash.
 * C-compatible error codes so the runtime's C API can report them. */
#ifndef DTPPO_FORMATS_BLOB_H
#define DTPPO_FORMATS_BLOB_H

#include <stddef.h>
#include <stdint.h>

#include "dtppo/formats/model_config.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DTPPO_BLOB_MAGIC "DTPB"
#define DTPPO_BLOB_VERSION                                                   \
  3u /* 1: float32 only; 2: fixed point with int16 streams (no longer read); \
        3: fixed point with int32 residual streams, int8 or int16 weights */
#define DTPPO_BLOB_HEADER_BYTES 128u
#define DTPPO_BLOB_ENTRY_BYTES 64u
#define DTPPO_BLOB_ALIGN 16u
#define DTPPO_BLOB_FLAG_FIXED 1u /* fixed-point numerics (version 3) */
/* Bundle action mappings (header offset 116; SPEC.md). */
#define DTPPO_ACTION_MAPPING_VELOCITY_AVIARY 0u /* v = speed_limit |a3| a[0:3]/|a[0:3]| */
#define DTPPO_ACTION_MAPPING_PER_AXIS 1u        /* v = speed_limit a[0:3] / max(1, |a[0:3]|) */
/* Bundle shield (header offset 120; SPEC.md "Range shield"): what filters the velocity setpoint. */
#define DTPPO_SHIELD_NONE 0u
#define DTPPO_SHIELD_RANGE 1u     /* the range shield; tensors shield.params and shield.rays follow */
#define DTPPO_SHIELD_PARAMS 10u   /* shield.params: the f32 values of SPEC.md's table */
#define DTPPO_SHIELD_PARAMS_V1 8u /* ... as written before face_tolerance (indices 8, 9 read as 0) */
#define DTPPO_SHIELD_PARAMS_V2 9u /* ... as written before circle_tolerance (index 9 reads as 0) */
#define DTPPO_OBS_RANGE_SCAN 73u  /* obs layout 1: the range scan's first index; n_rays = obs_dim - 73 */
#define DTPPO_OBS_VEL 6u          /* obs layout 1: the drone's velocity (3, m/s, ENU) */
#define DTPPO_SCALE_NONE 0u
#define DTPPO_SCALE_TENSOR 1u  /* one {i32 m, i32 e} record: real = q m 2^-e */
#define DTPPO_SCALE_CHANNEL 2u /* shape[0] records, one per output channel */

enum dtppo_dtype { DTPPO_DTYPE_F32 = 0, DTPPO_DTYPE_I8 = 1, DTPPO_DTYPE_I16 = 2, DTPPO_DTYPE_I32 = 3 };

enum dtppo_fmt_error {
  DTPPO_FMT_OK = 0,
  DTPPO_FMT_E_NULL = 1,          /* null blob pointer */
  DTPPO_FMT_E_ALIGN = 2,         /* blob start or a tensor not 16-byte aligned */
  DTPPO_FMT_E_TRUNCATED = 3,     /* shorter than the header or than total_size */
  DTPPO_FMT_E_MAGIC = 4,         /* not "DTPB" */
  DTPPO_FMT_E_VERSION_NEWER = 5, /* made by a newer format version */
  DTPPO_FMT_E_VERSION = 6,       /* version 0 / unknown */
  DTPPO_FMT_E_HEADER = 7,        /* header_size, table offset or reserved bytes wrong */
  DTPPO_FMT_E_CRC = 8,           /* CRC32 mismatch */
  DTPPO_FMT_E_FLAGS = 9,         /* unknown or unsupported flag bits */
  DTPPO_FMT_E_CONFIG = 10,       /* model config value not allowed */
  DTPPO_FMT_E_ABSURD = 11,       /* a size beyond the format's limits */
  DTPPO_FMT_E_BUNDLE = 12,       /* policy bundle field invalid (layout version 0, rate 0, speed limit) */
  DTPPO_FMT_E_TENSOR_COUNT = 13, /* tensor count disagrees with the config */
  DTPPO_FMT_E_TABLE = 14,        /* tensor table past the end */
  DTPPO_FMT_E_NAME = 15,         /* tensor name not the expected one (or not NUL-terminated) */
  DTPPO_FMT_E_DTYPE = 16,        /* dtype unknown or not allowed here */
  DTPPO_FMT_E_SHAPE = 17,        /* shape disagrees with the config */
  DTPPO_FMT_E_OFFSET = 18,       /* tensor data outside the data section */
  DTPPO_FMT_E_SIZE = 19,         /* data_bytes != numel * element size */
  DTPPO_FMT_E_SCALE = 20,        /* scale record missing, misplaced or out of range */
  DTPPO_FMT_E_VALUE = 21,        /* a value is not finite (or norm.var negative) */
  DTPPO_FMT_ERROR_COUNT = 22
};

/* One line, no trailing newline; "unknown error" for an unknown code. */
const char* dtppo_fmt_strerror(int code);

/* CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and final xor
 * 0xFFFFFFFF): crc32("123456789") = 0xCBF43926. Pass 0 as `crc` to start. */
uint32_t dtppo_crc32(uint32_t crc, const void* data, size_t len);

#ifdef __cplusplus
}
#endif

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>

namespace dtppo::formats {

// The observation offsets the C macros above spell for the shield's inputs are the contract's
// (policy_input.h, through model_config.h).
static_assert(DTPPO_OBS_RANGE_SCAN == static_cast<unsigned>(kObsRangeScan) &&
                  DTPPO_OBS_VEL == static_cast<unsigned>(kObsVel),
              "blob.h's observation offsets are policy_input.h's");

struct BlobBundle {
  std::uint32_t obs_layout_version;          // sim observation layout version (1)
  std::uint32_t decision_mhz;                // decision rate in millihertz (48 Hz = 48000)
  float speed_limit;                         // m/s; how an action becomes a velocity: action_mapping
  float action_clip;                         // actions are clipped to [-action_clip, action_clip] (1.0)
  std::uint32_t action_mapping;              // DTPPO_ACTION_MAPPING_*: 0 VelocityAviary, 1 per-axis
  std::uint32_t shield = DTPPO_SHIELD_NONE;  // DTPPO_SHIELD_*: the policy was trained behind it
};

constexpr const char* kShieldParamsName = "shield.params";  // f32[DTPPO_SHIELD_PARAMS]
constexpr const char* kShieldRaysName = "shield.rays";      // f32[n_rays, 3]

struct BlobTensor {
  const char* name;  // points into the blob (NUL-terminated, checked)
  std::uint32_t dtype;
  std::uint32_t ndim;
  std::uint32_t shape[4];
  const void* data;  // in place, 16-byte aligned
  std::uint32_t bytes;
  const std::int32_t* scales;  // {mult, shift} pairs or nullptr
  std::uint32_t n_scales;
};

// A validated blob. All pointers point into the caller's bytes.
class BlobView {
 public:
  // Validates everything (SPEC.md, section Validation) and returns a
  // dtppo_fmt_error code; on failure the view stays empty.
  int open(const void* blob, std::size_t len);

  bool valid() const { return base_ != nullptr; }
  const ModelConfig& config() const { return config_; }
  const BlobBundle& bundle() const { return bundle_; }
  std::uint32_t flags() const { return flags_; }
  std::uint32_t arena_bytes() const { return arena_bytes_; }
  std::uint32_t total_bytes() const { return total_; }
  std::uint32_t crc() const { return crc_; }
  std::uint32_t tensor_count() const { return n_tensors_; }
  // Index in canonical order; false past the end.
  bool tensor(std::uint32_t index, BlobTensor* out) const;
  // Looks a tensor up by name; nullptr if absent. Valid only after open() == 0.
  const float* find_f32(const char* name) const;
  // Any dtype; false if absent.
  bool find(const char* name, BlobTensor* out) const;
  // The range shield's face_tolerance (shield.params[8]); 0 for a blob of 8 parameters (written before
  // it existed) or without a shield.
  float shield_face_tolerance() const;
  // The range shield's circle_tolerance (shield.params[9]); 0 for a blob of 8 or 9 parameters or without
  // a shield.
  float shield_circle_tolerance() const;
  // shield.params[index], 0 when the blob's shield has fewer parameters or there is none.
  float shield_param(std::uint32_t index) const;
  bool fixed() const { return (flags_ & DTPPO_BLOB_FLAG_FIXED) != 0u; }
  std::uint32_t version() const { return version_; }

 private:
  const std::uint8_t* base_ = nullptr;
  ModelConfig config_{};
  BlobBundle bundle_{};
  std::uint32_t flags_ = 0, arena_bytes_ = 0, total_ = 0, crc_ = 0, n_tensors_ = 0, version_ = 0;
};

// Little-endian loads (the blob's byte order, whatever the host's).
inline std::uint32_t load_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace dtppo::formats
#endif

#endif
