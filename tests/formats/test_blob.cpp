// formats/: writer -> reader round trip, and one specific error per kind of bad
// blob (SPEC.md, section Validation). Mutations behind the CRC re-fix the CRC
// so the check that is meant to fire is the one that fires.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>

#include "dtppo/formats/blob.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {
namespace {

ModelConfig mcu() {
  ModelConfig c{};
  EXPECT_TRUE(config_preset("mcu", &c));
  return c;
}

BlobContents contents(const ModelConfig& c) {
  BlobContents bc;
  bc.config = c;
  bc.bundle = BlobBundle{1u, 48000u, 0.25f, 1.0f, DTPPO_ACTION_MAPPING_VELOCITY_AVIARY};
  bc.arena_bytes = 12345;
  float k = 0.0f;
  for_each_tensor(c, [&](std::uint32_t, const TensorSpec& s) {
    std::vector<float> v(spec_numel(s));
    for (auto& x : v) x = (k += 0.001f);
    bc.tensors[s.name] = v;
  });
  return bc;
}

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_u32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return load_u32(b.data() + at);
}
void fix_crc(std::vector<std::uint8_t>& b) {
  put_u32(b, 16, dtppo_crc32(0, b.data() + 20, get_u32(b, 12) - 20));
}

int open_bytes(const std::vector<std::uint8_t>& b, std::size_t len) {
  AlignedBlob a = aligned_copy(b.data(), b.size());
  BlobView v;
  return v.open(a.data(), len);
}
int open_bytes(const std::vector<std::uint8_t>& b) {
  return open_bytes(b, b.size());
}

constexpr std::size_t kEntry0 = DTPPO_BLOB_HEADER_BYTES;

TEST(Crc32, KnownValue) {
  EXPECT_EQ(dtppo_crc32(0, "123456789", 9), 0xCBF43926u);
  // incremental == one shot
  EXPECT_EQ(dtppo_crc32(dtppo_crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
}

TEST(Blob, RoundTripEveryVariant) {
  for (std::uint32_t enc = 0; enc <= 3; ++enc) {
    for (std::uint32_t mode = 0; mode <= 1; ++mode) {
      for (std::uint32_t res = 0; res <= 1; ++res) {
        ModelConfig c = mcu();
        c.encoder = enc;
        c.temporal_mode = mode;
        c.residual = res;
        BlobContents bc = contents(c);
        bc.bundle.action_mapping = res;  // both mappings round-trip

        const auto bytes = write_blob(bc);
        AlignedBlob a = aligned_copy(bytes.data(), bytes.size());
        BlobView v;
        ASSERT_EQ(v.open(a.data(), a.size), DTPPO_FMT_OK) << dtppo_fmt_strerror(v.open(a.data(), a.size));
        EXPECT_EQ(std::memcmp(&v.config(), &c, sizeof c), 0);
        EXPECT_EQ(v.bundle().decision_mhz, 48000u);
        EXPECT_EQ(v.bundle().speed_limit, 0.25f);
        EXPECT_EQ(v.bundle().action_mapping, res);
        EXPECT_EQ(v.arena_bytes(), 12345u);
        EXPECT_EQ(v.tensor_count(), tensor_count(c));
        EXPECT_EQ(bytes.size() % 16, 0u);
        for_each_tensor(c, [&](std::uint32_t i, const TensorSpec& s) {
          BlobTensor t{};
          ASSERT_TRUE(v.tensor(i, &t));
          EXPECT_STREQ(t.name, s.name);
          EXPECT_EQ(reinterpret_cast<std::uintptr_t>(t.data) % 16, 0u);
          const float* f = v.find_f32(s.name);
          ASSERT_NE(f, nullptr);
          EXPECT_EQ(std::memcmp(f, bc.tensors.at(s.name).data(), t.bytes), 0) << s.name;
        });
        EXPECT_EQ(v.find_f32("no.such"), nullptr);
      }
    }
  }
}

TEST(Blob, TensorSetMatchesModelMd) {
  ModelConfig c{};
  ASSERT_TRUE(config_preset("paper", &c));
  std::map<std::string, std::vector<std::uint32_t>> got;
  for_each_tensor(c, [&](std::uint32_t, const TensorSpec& s) {
    got[s.name] = std::vector<std::uint32_t>(s.shape, s.shape + s.ndim);
  });
  EXPECT_EQ(got.at("sp.in_o.w"), (std::vector<std::uint32_t>{149, 97}));
  EXPECT_EQ(got.at("sp.pos"), (std::vector<std::uint32_t>{16, 149}));
  EXPECT_EQ(got.at("sp.exists"), (std::vector<std::uint32_t>{2, 149}));
  EXPECT_EQ(got.at("sp.blk2.attn.wq"), (std::vector<std::uint32_t>{150, 149}));
  EXPECT_EQ(got.at("sp.blk0.attn.wo"), (std::vector<std::uint32_t>{149, 150}));
  EXPECT_EQ(got.at("tp.blk1.mlp.w1"), (std::vector<std::uint32_t>{596, 149}));
  EXPECT_EQ(got.at("tp.pos"), (std::vector<std::uint32_t>{20, 149}));
  EXPECT_EQ(got.at("res.w"), (std::vector<std::uint32_t>{149, 91}));
  EXPECT_EQ(got.at("actor.w2"), (std::vector<std::uint32_t>{4, 149}));
  EXPECT_EQ(got.count("sp.blk3.ln1.g"), 0u);
  EXPECT_EQ(got.count("critic.w1"), 0u);
  EXPECT_EQ(got.size(), 2u + 9u + 3u * 16u + 2u + 3u + 3u * 16u + 2u + 2u + 4u);
  c.encoder = DTPPO_ENCODER_MLP;
  got.clear();
  for_each_tensor(c, [&](std::uint32_t, const TensorSpec& s) {
    got[s.name] = std::vector<std::uint32_t>(s.shape, s.shape + s.ndim);
  });
  EXPECT_EQ(got.at("mlp_enc.w1"), (std::vector<std::uint32_t>{149, 5 * (97 + 4 + 2)}));
  EXPECT_EQ(got.count("tp.in.w"), 0u);
}

struct Mutation {
  const char* what;
  int expect;
  bool refix_crc;
  std::function<void(std::vector<std::uint8_t>&)> apply;
};

TEST(Blob, EveryBadInputHasItsOwnError) {
  const ModelConfig c = mcu();
  const auto good = write_blob(contents(c));
  const std::uint32_t n = tensor_count(c);
  const std::size_t last = kEntry0 + (n - 1) * DTPPO_BLOB_ENTRY_BYTES;
  const std::vector<Mutation> ms = {
      {"wrong magic", DTPPO_FMT_E_MAGIC, false, [](auto& b) { b[0] = 'X'; }},
      {"newer version", DTPPO_FMT_E_VERSION_NEWER, false, [](auto& b) { put_u32(b, 4, 4); }},
      {"version 3 with an unknown flag", DTPPO_FMT_E_FLAGS, true,
       [](auto& b) {
         put_u32(b, 4, 3);
         put_u32(b, 20, 3);
       }},
      {"version 3 fixed flag, f32 tensors", DTPPO_FMT_E_TENSOR_COUNT, true,
       [](auto& b) {
         put_u32(b, 4, 3);
         put_u32(b, 20, 1);
       }},
      {"version 2 fixed point (int16 streams, no longer read)", DTPPO_FMT_E_VERSION, true,
       [](auto& b) {
         put_u32(b, 4, 2);
         put_u32(b, 20, 1);
       }},
      {"version 2 with an unknown flag", DTPPO_FMT_E_FLAGS, true,
       [](auto& b) {
         put_u32(b, 4, 2);
         put_u32(b, 20, 3);
       }},
      {"version 0", DTPPO_FMT_E_VERSION, false, [](auto& b) { put_u32(b, 4, 0); }},
      {"header size", DTPPO_FMT_E_HEADER, false, [](auto& b) { put_u32(b, 8, 64); }},
      {"total_size past the end", DTPPO_FMT_E_TRUNCATED, false,
       [](auto& b) { put_u32(b, 12, get_u32(b, 12) + 16); }},
      {"crc mismatch", DTPPO_FMT_E_CRC, false, [](auto& b) { b[b.size() - 1] ^= 1; }},
      {"crc field", DTPPO_FMT_E_CRC, false, [](auto& b) { b[16] ^= 0x80; }},
      {"unknown flag", DTPPO_FMT_E_FLAGS, true, [](auto& b) { put_u32(b, 20, 2); }},
      {"fixed flag in a version 1 blob", DTPPO_FMT_E_FLAGS, true, [](auto& b) { put_u32(b, 20, 1); }},
      {"reserved byte", DTPPO_FMT_E_HEADER, true, [](auto& b) { b[124] = 1; }},
      {"unknown shield", DTPPO_FMT_E_BUNDLE, true, [](auto& b) { put_u32(b, 120, 7); }},
      {"encoder 9", DTPPO_FMT_E_CONFIG, true, [](auto& b) { put_u32(b, 40 + 4 * 12, 9); }},
      {"d_model 0", DTPPO_FMT_E_CONFIG, true, [](auto& b) { put_u32(b, 40 + 4 * 3, 0); }},
      {"absurd d_model", DTPPO_FMT_E_ABSURD, true, [](auto& b) { put_u32(b, 40 + 4 * 3, 0x40000000u); }},
      {"absurd window", DTPPO_FMT_E_ABSURD, true, [](auto& b) { put_u32(b, 40 + 4 * 10, 1000000u); }},
      {"layout version 0", DTPPO_FMT_E_BUNDLE, true, [](auto& b) { put_u32(b, 100, 0); }},
      {"speed limit NaN", DTPPO_FMT_E_BUNDLE, true, [](auto& b) { put_u32(b, 108, 0x7FC00000u); }},
      {"speed limit negative", DTPPO_FMT_E_BUNDLE, true, [](auto& b) { put_u32(b, 108, 0xBF800000u); }},
      {"action mapping unknown", DTPPO_FMT_E_BUNDLE, true, [](auto& b) { put_u32(b, 116, 2); }},
      {"tensor count", DTPPO_FMT_E_TENSOR_COUNT, true, [](auto& b) { put_u32(b, 24, get_u32(b, 24) - 1); }},
      {"config disagrees with tensors (d_model)", DTPPO_FMT_E_SHAPE, true,
       [](auto& b) { put_u32(b, 40 + 4 * 3, 33); }},
      {"config disagrees with tensors (encoder)", DTPPO_FMT_E_TENSOR_COUNT, true,
       [](auto& b) { put_u32(b, 40 + 4 * 12, DTPPO_ENCODER_MLP); }},
      {"table offset", DTPPO_FMT_E_HEADER, true, [](auto& b) { put_u32(b, 28, 256); }},
      {"tensor name", DTPPO_FMT_E_NAME, true, [](auto& b) { b[kEntry0 + 5] = 'X'; }},
      {"name not terminated", DTPPO_FMT_E_NAME, true,
       [](auto& b) { std::memset(b.data() + kEntry0, 'a', kNameBytes); }},
      {"dtype unknown", DTPPO_FMT_E_DTYPE, true, [](auto& b) { b[kEntry0 + 32] = 7; }},
      {"dtype i8 in an f32 blob", DTPPO_FMT_E_DTYPE, true, [](auto& b) { b[kEntry0 + 32] = DTPPO_DTYPE_I8; }},
      {"ndim", DTPPO_FMT_E_SHAPE, true, [](auto& b) { b[kEntry0 + 33] = 2; }},
      {"shape", DTPPO_FMT_E_SHAPE, true, [](auto& b) { put_u32(b, kEntry0 + 36, 98); }},
      {"misaligned tensor", DTPPO_FMT_E_ALIGN, true,
       [](auto& b) { put_u32(b, kEntry0 + 52, get_u32(b, kEntry0 + 52) + 4); }},
      {"offset past the end", DTPPO_FMT_E_OFFSET, true,
       [last](auto& b) { put_u32(b, last + 52, 0xFFFFFFF0u); }},
      {"offset into the table", DTPPO_FMT_E_OFFSET, true, [](auto& b) { put_u32(b, kEntry0 + 52, 128); }},
      {"bytes past the end", DTPPO_FMT_E_OFFSET, true,
       [last](auto& b) { put_u32(b, last + 56, 0x7FFFFFFFu); }},
      {"bytes disagree with shape", DTPPO_FMT_E_SIZE, true, [](auto& b) { put_u32(b, kEntry0 + 56, 4); }},
      {"scale on an f32 tensor", DTPPO_FMT_E_SCALE, true, [](auto& b) { b[kEntry0 + 34] = 1; }},
      {"NaN weight", DTPPO_FMT_E_VALUE, true,
       [last](auto& b) { put_u32(b, get_u32(b, last + 52), 0x7FC00000u); }},
      {"negative variance", DTPPO_FMT_E_VALUE, true,
       [](auto& b) { put_u32(b, get_u32(b, kEntry0 + DTPPO_BLOB_ENTRY_BYTES + 52), 0xBF800000u); }},
  };
  ASSERT_EQ(open_bytes(good), DTPPO_FMT_OK);
  std::vector<bool> seen(DTPPO_FMT_ERROR_COUNT, false);
  for (const auto& m : ms) {
    auto b = good;
    m.apply(b);
    if (m.refix_crc) fix_crc(b);
    const int rc = open_bytes(b);
    EXPECT_EQ(rc, m.expect) << m.what << ": got " << dtppo_fmt_strerror(rc);
    seen[static_cast<std::size_t>(rc)] = true;
  }
  // Truncation anywhere: never OK, never a read past `len` (ASan preset checks that).
  for (std::size_t len : {std::size_t{0}, std::size_t{4}, std::size_t{127}, std::size_t{128}, good.size() / 2,
                          good.size() - 1}) {
    const int rc = open_bytes(good, len);
    EXPECT_EQ(rc, DTPPO_FMT_E_TRUNCATED) << "len " << len;
  }
  BlobView v;
  EXPECT_EQ(v.open(nullptr, 100), DTPPO_FMT_E_NULL);
  AlignedBlob a = aligned_copy(good.data(), good.size());
  std::vector<std::uint8_t> shifted(good.size() + 32);
  std::uint8_t* odd =
      shifted.data() + ((16u - (reinterpret_cast<std::uintptr_t>(shifted.data()) & 15u)) & 15u) + 4;
  std::memcpy(odd, good.data(), good.size());
  EXPECT_EQ(v.open(odd, good.size()), DTPPO_FMT_E_ALIGN);
  // Every message is a distinct, non-empty line.
  for (int e = 0; e < DTPPO_FMT_ERROR_COUNT; ++e) {
    EXPECT_NE(std::string(dtppo_fmt_strerror(e)), "blob: unknown error");
    EXPECT_EQ(std::string(dtppo_fmt_strerror(e)).find('\n'), std::string::npos);
    for (int f = 0; f < e; ++f) EXPECT_STRNE(dtppo_fmt_strerror(e), dtppo_fmt_strerror(f));
  }
  EXPECT_STREQ(dtppo_fmt_strerror(999), "blob: unknown error");
}

// A blob that asks for the range shield (SPEC.md "Range shield"): its parameters and ray directions.
BlobContents with_shield(BlobContents bc) {
  bc.bundle.shield = DTPPO_SHIELD_RANGE;
  bc.tensors[kShieldParamsName] = {0.04f, 0.08f, 2.0f, 1.0f / 3, 0.2f, 16.0f, 0.06f, 2.0f, 0.001f, 0.002f};
  const std::uint32_t n_rays = bc.config.obs_dim - DTPPO_OBS_RANGE_SCAN;
  std::vector<float> rays;
  for (std::uint32_t k = 0; k < n_rays; ++k) {
    const double a = 2 * 3.14159265358979 * k / n_rays;
    rays.insert(rays.end(), {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f});
  }
  bc.tensors[kShieldRaysName] = rays;
  return bc;
}

TEST(Blob, ShieldRoundTripsAndItsBadValuesAreErrors) {
  const BlobContents bc = with_shield(contents(mcu()));
  const auto bytes = write_blob(bc);
  AlignedBlob a = aligned_copy(bytes.data(), bytes.size());
  BlobView v;
  ASSERT_EQ(v.open(a.data(), a.size), DTPPO_FMT_OK);
  EXPECT_EQ(v.bundle().shield, DTPPO_SHIELD_RANGE);
  EXPECT_EQ(get_u32(bytes, 120), DTPPO_SHIELD_RANGE);
  ASSERT_NE(v.find_f32(kShieldParamsName), nullptr);
  EXPECT_FLOAT_EQ(v.find_f32(kShieldParamsName)[5], 16.0f);
  EXPECT_FLOAT_EQ(v.find_f32(kShieldRaysName)[3 * 1 + 0], bc.tensors.at(kShieldRaysName)[3]);
  // Without a shield the same model's blob has two tensors fewer and reads shield 0.
  const auto plain = write_blob(contents(mcu()));
  AlignedBlob pa = aligned_copy(plain.data(), plain.size());
  ASSERT_EQ(v.open(pa.data(), pa.size), DTPPO_FMT_OK);
  EXPECT_EQ(v.bundle().shield, DTPPO_SHIELD_NONE);
  EXPECT_EQ(get_u32(bytes, 24), get_u32(plain, 24) + 2);

  // Claiming a shield without its tensors, or an unknown one.
  auto claims = plain;
  put_u32(claims, 120, DTPPO_SHIELD_RANGE);
  fix_crc(claims);
  EXPECT_EQ(open_bytes(claims), DTPPO_FMT_E_TENSOR_COUNT);
  put_u32(claims, 120, 2);
  fix_crc(claims);
  EXPECT_EQ(open_bytes(claims), DTPPO_FMT_E_BUNDLE);
  // Blobs written before face_tolerance (8 parameters) or circle_tolerance (9) still open, and read the
  // missing ones as 0; 7 or 11 do not.
  EXPECT_FLOAT_EQ(v.open(a.data(), a.size) == DTPPO_FMT_OK ? v.shield_circle_tolerance() : -1.0f,
                  bc.tensors.at(kShieldParamsName)[9]);
  for (const std::size_t n : {std::size_t{8}, std::size_t{9}, std::size_t{7}, std::size_t{11}}) {
    BlobContents b = bc;
    b.tensors[kShieldParamsName].resize(n, 0.0f);
    if (n == 8 || n == 9) {
      const auto older = write_blob(b);
      AlignedBlob oa = aligned_copy(older.data(), older.size());
      ASSERT_EQ(v.open(oa.data(), oa.size), DTPPO_FMT_OK) << n;
      EXPECT_FLOAT_EQ(v.shield_face_tolerance(), n == 9 ? bc.tensors.at(kShieldParamsName)[8] : 0.0f);
      EXPECT_EQ(v.shield_circle_tolerance(), 0.0f);
    } else {
      EXPECT_THROW(write_blob(b), std::runtime_error) << n << " parameters";
    }
  }
  // Values outside SPEC.md's table.
  for (const auto& bad : std::vector<std::pair<int, float>>{{5, 0.5f},
                                                            {5, 0.0f},
                                                            {2, 0.0f},
                                                            {3, -1.0f},
                                                            {0, -0.01f},
                                                            {6, 0.0f},
                                                            {7, 0.0f},
                                                            {8, -0.001f},
                                                            {8, 2.0f},
                                                            {9, -0.001f},
                                                            {9, 2.0f}}) {
    BlobContents b = bc;
    b.tensors[kShieldParamsName][static_cast<std::size_t>(bad.first)] = bad.second;
    EXPECT_EQ(open_bytes(write_blob(b)), DTPPO_FMT_E_VALUE) << "param " << bad.first << " = " << bad.second;
  }
  BlobContents long_ray = bc;
  long_ray.tensors[kShieldRaysName][0] = 1.1f;
  EXPECT_EQ(open_bytes(write_blob(long_ray)), DTPPO_FMT_E_VALUE);
  // The shield's tensors are float32 in a fixed-point blob too; the writer wants both of them.
  BlobContents missing = bc;
  missing.tensors.erase(kShieldRaysName);
  EXPECT_THROW(write_blob(missing), std::runtime_error);
}

TEST(Blob, WriterRejectsMissingExtraAndMisSized) {
  const ModelConfig c = mcu();
  auto bc = contents(c);
  bc.tensors.erase("actor.b2");
  EXPECT_THROW(write_blob(bc), std::runtime_error);
  bc = contents(c);
  bc.tensors["critic.w1"] = {1.0f};
  EXPECT_THROW(write_blob(bc), std::runtime_error);
  bc = contents(c);
  bc.tensors["actor.b2"].push_back(0.0f);
  EXPECT_THROW(write_blob(bc), std::runtime_error);
}

TEST(ModelConfigJson, RoundTripAndErrors) {
  for (const char* p : {"paper", "quick", "mcu"}) {
    ModelConfig c{};
    ASSERT_TRUE(config_preset(p, &c));
    c.temporal_mode = DTPPO_TEMPORAL_CAUSAL;
    const ModelConfig back = config_from_json(config_to_json(c));
    EXPECT_EQ(std::memcmp(&back, &c, sizeof c), 0) << p;
  }
  ModelConfig c{};
  ASSERT_TRUE(config_preset("paper", &c));
  const std::string j = config_to_json(c);
  EXPECT_NE(j.find("\"encoder\":\"dual_t\""), std::string::npos);
  EXPECT_NE(j.find("\"residual\":true"), std::string::npos);
  EXPECT_THROW(config_from_json("{"), std::runtime_error);
  EXPECT_THROW(config_from_json("[]"), std::runtime_error);
  auto edit = [&](const std::string& from, const std::string& to) {
    std::string s = j;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_THROW(config_from_json(edit("\"encoder\":\"dual_t\"", "\"encoder\":\"lstm\"")), std::runtime_error);
  EXPECT_THROW(config_from_json(edit("\"residual\":true", "\"residual\":1")), std::runtime_error);
  EXPECT_THROW(config_from_json(edit("\"d_model\":149", "\"d_model\":-1")), std::runtime_error);
  EXPECT_THROW(config_from_json(edit("\"d_model\":149,", "")), std::runtime_error);
  EXPECT_THROW(config_from_json(edit("\"d_model\":149", "\"d_model\":149,\"extra\":1")), std::runtime_error);
  EXPECT_THROW(config_from_json(edit("\"d_model\":149", "\"d_model\":0")), std::runtime_error);
}

TEST(ModelConfig, Presets) {
  ModelConfig c{};
  ASSERT_TRUE(config_preset("paper", &c));
  EXPECT_EQ(c.d_model, 149u);
  EXPECT_EQ(inner_dim(c), 150u);
  EXPECT_EQ(feat_dim(c), 97u);
  EXPECT_EQ(n_tokens(c), 16u);
  EXPECT_EQ(validate_config(c), 0);
  ASSERT_TRUE(config_preset("mcu", &c));
  EXPECT_EQ(validate_config(c), 0);
  EXPECT_FALSE(config_preset("huge", &c));
}

}  // namespace
}  // namespace dtppo::formats
