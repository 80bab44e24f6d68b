// The validating in-place reader of formats/SPEC.md. Every check happens
// before any pointer into the blob is handed out; every offset is compared
// against sizes already proven to lie inside the blob, with no arithmetic
// that could wrap (all operands are < 2^32 and summed in 64 bits).
#include "dtppo/formats/blob.h"
#include "dtppo/formats/tensors.h"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the blob stores little-endian data that the runtime reads in place"
#endif

namespace dtppo::formats {

namespace {

constexpr std::uint32_t kHdrVersion = 4, kHdrSize = 8, kHdrTotal = 12, kHdrCrc = 16, kHdrFlags = 20,
                        kHdrCount = 24, kHdrTable = 28, kHdrArena = 32, kHdrConfig = 40, kHdrBundle = 100,
                        kHdrMapping = 116, kHdrShield = 120, kHdrReserved = 124;

std::uint32_t elem_bytes(std::uint32_t dtype) {
  switch (dtype) {
    case DTPPO_DTYPE_F32: return 4;
    case DTPPO_DTYPE_I8: return 1;
    case DTPPO_DTYPE_I16: return 2;
    case DTPPO_DTYPE_I32: return 4;
    default: return 0;
  }
}

bool f32_bits_finite(std::uint32_t bits) {
  return (bits & 0x7F800000u) != 0x7F800000u;
}

float f32_from_bits(std::uint32_t bits) {
  float f;
  __builtin_memcpy(&f, &bits, sizeof f);
  return f;
}

bool name_equal(const std::uint8_t* field, const char* expect) {
  unsigned i = 0;
  for (; i < kNameBytes; ++i) {
    if (field[i] != static_cast<std::uint8_t>(expect[i])) return false;
    if (expect[i] == '\0') break;
  }
  if (i == kNameBytes) return false;  // not NUL-terminated
  for (; i < kNameBytes; ++i)
    if (field[i] != 0) return false;  // padding must be zero
  return true;
}

// The shield's numbers mean what SPEC.md says: margins and lag >= 0, braking and reaction > 0, passes a
// whole number in [1, 1000], radius and range > 0, every ray a unit vector. (Finite: checked with the
// tensor.)
bool shield_values_ok(const std::uint8_t* b, std::uint32_t first, std::uint32_t n_params,
                      std::uint32_t n_rays) {
  auto data = [&](std::uint32_t i) {
    const std::uint8_t* e =
        b + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(i) * DTPPO_BLOB_ENTRY_BYTES;
    return b + load_u32(e + 52);
  };
  float p[DTPPO_SHIELD_PARAMS] = {};
  for (std::uint32_t k = 0; k < n_params; ++k) p[k] = f32_from_bits(load_u32(data(first) + 4 * k));
  const float passes = p[5];
  if (!(p[0] >= 0 && p[1] >= 0 && p[2] > 0 && p[3] > 0 && p[4] >= 0 && p[6] > 0 && p[7] > 0)) return false;
  if (!(p[8] >= 0 && p[8] <= 1 && p[9] >= 0 && p[9] <= 1)) return false;
  if (!(passes >= 1 && passes <= 1000 && passes == static_cast<float>(static_cast<int>(passes))))
    return false;
  const std::uint8_t* r = data(first + 1);
  for (std::uint32_t k = 0; k < n_rays; ++k) {
    float n2 = 0;
    for (int a = 0; a < 3; ++a) {
      const float x = f32_from_bits(load_u32(r + 12 * k + 4 * a));
      n2 += x * x;
    }
    if (!(n2 > 0.998f && n2 < 1.002f)) return false;
  }
  return true;
}

}  // namespace

int BlobView::open(const void* blob, std::size_t len) {
  base_ = nullptr;
  if (blob == nullptr) return DTPPO_FMT_E_NULL;
  const auto* b = static_cast<const std::uint8_t*>(blob);
  if ((reinterpret_cast<std::uintptr_t>(b) & (DTPPO_BLOB_ALIGN - 1u)) != 0u) return DTPPO_FMT_E_ALIGN;
  if (len < DTPPO_BLOB_HEADER_BYTES) return DTPPO_FMT_E_TRUNCATED;
  if (b[0] != 'D' || b[1] != 'T' || b[2] != 'P' || b[3] != 'B') return DTPPO_FMT_E_MAGIC;
  const std::uint32_t version = load_u32(b + kHdrVersion);
  if (version > DTPPO_BLOB_VERSION) return DTPPO_FMT_E_VERSION_NEWER;
  if (version == 0u) return DTPPO_FMT_E_VERSION;
  if (version == 2u && load_u32(b + kHdrFlags) == DTPPO_BLOB_FLAG_FIXED)
    return DTPPO_FMT_E_VERSION;  // version-2 fixed point (int16 streams): re-convert the checkpoint
  if (load_u32(b + kHdrSize) != DTPPO_BLOB_HEADER_BYTES) return DTPPO_FMT_E_HEADER;
  const std::uint32_t total = load_u32(b + kHdrTotal);
  if (total < DTPPO_BLOB_HEADER_BYTES) return DTPPO_FMT_E_HEADER;
  if (static_cast<std::uint64_t>(total) > static_cast<std::uint64_t>(len)) return DTPPO_FMT_E_TRUNCATED;
  const std::uint32_t crc = load_u32(b + kHdrCrc);
  if (dtppo_crc32(0, b + kHdrCrc + 4, total - (kHdrCrc + 4)) != crc) return DTPPO_FMT_E_CRC;

  const std::uint32_t flags = load_u32(b + kHdrFlags);
  if (flags != 0u && !(version >= 3u && flags == DTPPO_BLOB_FLAG_FIXED)) return DTPPO_FMT_E_FLAGS;
  const bool fixed = flags == DTPPO_BLOB_FLAG_FIXED;
  for (std::uint32_t i = kHdrReserved; i < DTPPO_BLOB_HEADER_BYTES; ++i)
    if (b[i] != 0) return DTPPO_FMT_E_HEADER;
  if (load_u32(b + 36) != 0u) return DTPPO_FMT_E_HEADER;

  ModelConfig cfg{};
  std::uint32_t* words = &cfg.obs_dim;
  for (std::uint32_t i = 0; i < DTPPO_MODEL_CONFIG_WORDS; ++i) words[i] = load_u32(b + kHdrConfig + 4 * i);
  if (const int e = validate_config(cfg); e != DTPPO_FMT_OK) return e;

  BlobBundle bundle{};
  bundle.obs_layout_version = load_u32(b + kHdrBundle);
  bundle.decision_mhz = load_u32(b + kHdrBundle + 4);
  const std::uint32_t speed_bits = load_u32(b + kHdrBundle + 8), clip_bits = load_u32(b + kHdrBundle + 12);
  if (bundle.obs_layout_version == 0u || bundle.decision_mhz == 0u || !f32_bits_finite(speed_bits) ||
      !f32_bits_finite(clip_bits))
    return DTPPO_FMT_E_BUNDLE;
  bundle.speed_limit = f32_from_bits(speed_bits);
  bundle.action_clip = f32_from_bits(clip_bits);
  if (!(bundle.speed_limit > 0.0f) || !(bundle.action_clip > 0.0f)) return DTPPO_FMT_E_BUNDLE;
  if (fixed && clip_bits != 0x3F800000u) return DTPPO_FMT_E_BUNDLE;  // fixed point clips to exactly 1
  bundle.action_mapping = load_u32(b + kHdrMapping);
  if (bundle.action_mapping > DTPPO_ACTION_MAPPING_PER_AXIS) return DTPPO_FMT_E_BUNDLE;
  bundle.shield = load_u32(b + kHdrShield);
  if (bundle.shield > DTPPO_SHIELD_RANGE) return DTPPO_FMT_E_BUNDLE;
  const bool shield = bundle.shield == DTPPO_SHIELD_RANGE;
  if (shield && cfg.obs_dim <= DTPPO_OBS_RANGE_SCAN) return DTPPO_FMT_E_BUNDLE;

  const std::uint32_t n = load_u32(b + kHdrCount);
  const std::uint32_t n_canonical = ::dtppo::formats::tensor_count(cfg);
  const std::uint32_t n_model = n_canonical + (fixed ? 1u : 0u);  // + fx.params
  if (n != n_model + (shield ? 2u : 0u)) return DTPPO_FMT_E_TENSOR_COUNT;
  if (load_u32(b + kHdrTable) != DTPPO_BLOB_HEADER_BYTES) return DTPPO_FMT_E_HEADER;
  const std::uint64_t table_end = static_cast<std::uint64_t>(DTPPO_BLOB_HEADER_BYTES) +
                                  static_cast<std::uint64_t>(n) * DTPPO_BLOB_ENTRY_BYTES;
  if (table_end > total) return DTPPO_FMT_E_TABLE;

  int err = DTPPO_FMT_OK;
  std::uint64_t prev_end = table_end;  // tensors (and their scale records) follow the table in order
  auto check = [&](std::uint32_t i, const TensorSpec& spec) {
    if (err != DTPPO_FMT_OK) return;
    const std::uint8_t* e =
        b + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(i) * DTPPO_BLOB_ENTRY_BYTES;
    if (!name_equal(e, spec.name)) {
      err = DTPPO_FMT_E_NAME;
      return;
    }
    const bool is_params = fixed && i == n_canonical;
    const bool is_shield = i >= n_model;  // float32 in every blob
    const std::uint32_t dtype = e[32], ndim = e[33], scale_kind = e[34];
    if (e[35] != 0) {
      err = DTPPO_FMT_E_HEADER;
      return;
    }
    const std::uint32_t want_dtype = !fixed || is_shield ? 0u : is_params ? 3u : fixed_dtype(spec);
    const bool weight16 = want_dtype == DTPPO_DTYPE_I8 && dtype == DTPPO_DTYPE_I16;  // i8 or i16 weights
    if (elem_bytes(dtype) == 0u || (dtype != want_dtype && !weight16)) {
      err = DTPPO_FMT_E_DTYPE;
      return;
    }
    if (ndim != spec.ndim) {
      err = DTPPO_FMT_E_SHAPE;
      return;
    }
    std::uint64_t numel = 1;
    for (std::uint32_t k = 0; k < kMaxDims; ++k) {
      const std::uint32_t sh = load_u32(e + 36 + 4 * k);
      if (sh != (k < spec.ndim ? spec.shape[k] : 0u)) {
        err = DTPPO_FMT_E_SHAPE;
        return;
      }
      if (k < spec.ndim) numel *= sh;
    }
    const std::uint32_t off = load_u32(e + 52), bytes = load_u32(e + 56), scale_off = load_u32(e + 60);
    if ((off & (DTPPO_BLOB_ALIGN - 1u)) != 0u) {
      err = DTPPO_FMT_E_ALIGN;
      return;
    }
    if (static_cast<std::uint64_t>(off) < prev_end ||
        static_cast<std::uint64_t>(off) + static_cast<std::uint64_t>(bytes) > total) {
      err = DTPPO_FMT_E_OFFSET;
      return;
    }
    if (static_cast<std::uint64_t>(bytes) != numel * elem_bytes(dtype)) {
      err = DTPPO_FMT_E_SIZE;
      return;
    }
    prev_end = static_cast<std::uint64_t>(off) + bytes;
    const std::uint32_t want_kind = is_params || dtype == DTPPO_DTYPE_F32 ? DTPPO_SCALE_NONE
                                    : dtype == DTPPO_DTYPE_I8 || weight16 ? DTPPO_SCALE_CHANNEL
                                                                          : DTPPO_SCALE_TENSOR;
    if (scale_kind != want_kind || (want_kind == DTPPO_SCALE_NONE) != (scale_off == 0u)) {
      err = DTPPO_FMT_E_SCALE;
      return;
    }
    if (want_kind != DTPPO_SCALE_NONE) {
      const std::uint64_t n_rec = want_kind == DTPPO_SCALE_CHANNEL ? spec.shape[0] : 1u;
      if ((scale_off & (DTPPO_BLOB_ALIGN - 1u)) != 0u || scale_off < prev_end ||
          static_cast<std::uint64_t>(scale_off) + 8u * n_rec > total) {
        err = DTPPO_FMT_E_SCALE;
        return;
      }
      for (std::uint64_t r = 0; r < n_rec; ++r) {
        const std::uint32_t m = load_u32(b + scale_off + 8 * r), ex = load_u32(b + scale_off + 8 * r + 4);
        const bool ok =
            want_kind == DTPPO_SCALE_CHANNEL ? (m >= 1u && m < 32768u && ex <= 61u) : (m == 1u && ex <= 30u);
        if (!ok) {
          err = DTPPO_FMT_E_SCALE;
          return;
        }
      }
      prev_end = static_cast<std::uint64_t>(scale_off) + 8u * n_rec;
    }
    const std::uint8_t* d = b + off;
    if (dtype == DTPPO_DTYPE_F32) {
      const bool is_var = name_equal(e, "norm.var");
      for (std::uint32_t k = 0; k < bytes; k += 4) {
        const std::uint32_t bits = load_u32(d + k);
        if (!f32_bits_finite(bits) || (is_var && (bits & 0x80000000u) != 0u && (bits & 0x7FFFFFFFu) != 0u)) {
          err = DTPPO_FMT_E_VALUE;
          return;
        }
      }
    }
    if (is_params) {
      bool ok = load_u32(d) == kFxParamsVersion;
      for (std::uint32_t k = 1; k <= kFxSites; ++k) {
        const std::uint32_t f = load_u32(d + 4 * k);
        ok = ok && (fx_site_is_stream(k - 1) ? f >= 8u && f <= 30u : f <= 15u);
      }
      const std::uint32_t fd = feat_dim(cfg);
      for (std::uint32_t k = 0; k < fd; ++k) {
        const std::uint32_t m = load_u32(d + 4 * (1 + kFxSites + 3 * k + 1));
        const std::uint32_t ex = load_u32(d + 4 * (1 + kFxSites + 3 * k + 2));
        ok = ok && m < 32768u && ex <= 61u;
      }
      if (!ok) err = DTPPO_FMT_E_VALUE;
    }
  };
  for_each_tensor(cfg, check);
  if (err != DTPPO_FMT_OK) return err;
  if (fixed) {
    TensorSpec ps{};
    detail::NameBuf(ps).str(kFxParamsName);
    ps.ndim = 1;
    ps.shape[0] = fx_params_len(cfg);
    check(n_canonical, ps);
    if (err != DTPPO_FMT_OK) return err;
  }
  if (shield) {
    TensorSpec ps{}, rs{};
    detail::NameBuf(ps).str(kShieldParamsName);
    ps.ndim = 1;
    // 10 values, or the 8 or 9 of a blob written before face_tolerance or circle_tolerance (which then
    // read as 0).
    const std::uint8_t* pe =
        b + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(n_model) * DTPPO_BLOB_ENTRY_BYTES;
    const std::uint32_t n_params = load_u32(pe + 36);
    ps.shape[0] = n_params == DTPPO_SHIELD_PARAMS_V1 || n_params == DTPPO_SHIELD_PARAMS_V2
                      ? n_params
                      : DTPPO_SHIELD_PARAMS;
    check(n_model, ps);
    detail::NameBuf(rs).str(kShieldRaysName);
    rs.ndim = 2;
    rs.shape[0] = cfg.obs_dim - DTPPO_OBS_RANGE_SCAN;
    rs.shape[1] = 3;
    check(n_model + 1, rs);
    if (err != DTPPO_FMT_OK) return err;
    if (!shield_values_ok(b, n_model, ps.shape[0], rs.shape[0])) return DTPPO_FMT_E_VALUE;
  }

  base_ = b;
  config_ = cfg;
  bundle_ = bundle;
  flags_ = flags;
  arena_bytes_ = load_u32(b + kHdrArena);
  total_ = total;
  crc_ = crc;
  n_tensors_ = n;
  version_ = version;
  return DTPPO_FMT_OK;
}

bool BlobView::tensor(std::uint32_t index, BlobTensor* out) const {
  if (base_ == nullptr || index >= n_tensors_) return false;
  const std::uint8_t* e =
      base_ + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(index) * DTPPO_BLOB_ENTRY_BYTES;
  out->name = reinterpret_cast<const char*>(e);
  out->dtype = e[32];
  out->ndim = e[33];
  for (std::uint32_t k = 0; k < kMaxDims; ++k) out->shape[k] = load_u32(e + 36 + 4 * k);
  out->data = base_ + load_u32(e + 52);
  out->bytes = load_u32(e + 56);
  const std::uint32_t kind = e[34], soff = load_u32(e + 60);
  out->scales = kind == 0u ? nullptr : reinterpret_cast<const std::int32_t*>(base_ + soff);
  out->n_scales = kind == DTPPO_SCALE_CHANNEL ? out->shape[0] : (kind == DTPPO_SCALE_TENSOR ? 1u : 0u);
  return true;
}

bool BlobView::find(const char* name, BlobTensor* out) const {
  if (base_ == nullptr) return false;
  for (std::uint32_t i = 0; i < n_tensors_; ++i) {
    const std::uint8_t* e =
        base_ + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(i) * DTPPO_BLOB_ENTRY_BYTES;
    if (name_equal(e, name)) return tensor(i, out);
  }
  return false;
}

float BlobView::shield_param(std::uint32_t index) const {
  BlobTensor t{};
  const float* p = find_f32(kShieldParamsName);
  return p != nullptr && find(kShieldParamsName, &t) && t.shape[0] > index ? p[index] : 0.0f;
}

float BlobView::shield_face_tolerance() const {
  return shield_param(8);
}

float BlobView::shield_circle_tolerance() const {
  return shield_param(9);
}

const float* BlobView::find_f32(const char* name) const {
  if (base_ == nullptr) return nullptr;
  for (std::uint32_t i = 0; i < n_tensors_; ++i) {
    const std::uint8_t* e =
        base_ + DTPPO_BLOB_HEADER_BYTES + static_cast<std::size_t>(i) * DTPPO_BLOB_ENTRY_BYTES;
    if (name_equal(e, name) && e[32] == DTPPO_DTYPE_F32)
      return reinterpret_cast<const float*>(base_ + load_u32(e + 52));
  }
  return nullptr;
}

}  // namespace dtppo::formats

extern "C" const char* dtppo_fmt_strerror(int code) {
  switch (code) {
    case DTPPO_FMT_OK: return "ok";
    case DTPPO_FMT_E_NULL: return "blob: null pointer";
    case DTPPO_FMT_E_ALIGN: return "blob: blob start or tensor data not 16-byte aligned";
    case DTPPO_FMT_E_TRUNCATED: return "blob: truncated (shorter than its header or its total_size)";
    case DTPPO_FMT_E_MAGIC: return "blob: wrong magic (not a DTPB runtime blob)";
    case DTPPO_FMT_E_VERSION_NEWER: return "blob: made by a newer format version than this reader";
    case DTPPO_FMT_E_VERSION: return "blob: unsupported format version";
    case DTPPO_FMT_E_HEADER: return "blob: malformed header (header size, table offset or reserved bytes)";
    case DTPPO_FMT_E_CRC: return "blob: CRC32 mismatch (corrupted)";
    case DTPPO_FMT_E_FLAGS: return "blob: unknown or unsupported flags";
    case DTPPO_FMT_E_CONFIG: return "blob: model config value not allowed";
    case DTPPO_FMT_E_ABSURD: return "blob: model size beyond the format's limits";
    case DTPPO_FMT_E_BUNDLE:
      return "blob: invalid policy bundle (layout version, decision rate, speed limit, clip)";
    case DTPPO_FMT_E_TENSOR_COUNT: return "blob: tensor count disagrees with the model config";
    case DTPPO_FMT_E_TABLE: return "blob: tensor table extends past the end";
    case DTPPO_FMT_E_NAME: return "blob: tensor name is not the one the model config expects at this index";
    case DTPPO_FMT_E_DTYPE: return "blob: tensor dtype unknown or not allowed";
    case DTPPO_FMT_E_SHAPE: return "blob: tensor shape disagrees with the model config";
    case DTPPO_FMT_E_OFFSET: return "blob: tensor data outside the data section or overlapping";
    case DTPPO_FMT_E_SIZE: return "blob: tensor byte size disagrees with its shape and dtype";
    case DTPPO_FMT_E_SCALE: return "blob: tensor scale record missing or invalid";
    case DTPPO_FMT_E_VALUE: return "blob: tensor holds a non-finite value (or a negative variance)";
    default: return "blob: unknown error";
  }
}
