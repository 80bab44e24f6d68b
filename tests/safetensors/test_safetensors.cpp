#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "safetensors/safetensors.h"

using namespace dtppo::formats;

namespace {

Safetensors sample() {
  Safetensors f;
  f.metadata["model"] = R"({"d_model": 8})";
  const float w[6] = {1, 2, 3, 4, 5, -6.5f};
  const double v[2] = {0.125, -1e-300};
  const std::int64_t step[1] = {42};
  f.tensors.push_back(tensor_f32("sp.in_o.w", {2, 3}, w));
  f.tensors.push_back(tensor_f64("norm.var", {2}, v));
  f.tensors.push_back(tensor_i64("opt.step", {}, step));
  return f;
}

std::string parse_error(std::vector<std::uint8_t> bytes) {
  try {
    parse_safetensors(bytes.data(), bytes.size(), "x.safetensors");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

void set_header(std::vector<std::uint8_t>& bytes, const std::string& json) {
  std::vector<std::uint8_t> out(8 + json.size());
  for (int i = 0; i < 8; ++i)
    out[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(json.size() >> (8 * i));
  std::memcpy(out.data() + 8, json.data(), json.size());
  bytes = out;
}

}  // namespace

TEST(Safetensors, RoundTripsThroughAFile) {
  const auto path = (std::filesystem::temp_directory_path() / "dtppo_st_roundtrip.safetensors").string();
  write_safetensors(path, sample());
  const auto back = read_safetensors(path);
  EXPECT_EQ(back.metadata.at("model"), R"({"d_model": 8})");
  ASSERT_NE(back.find("sp.in_o.w"), nullptr);
  EXPECT_EQ(back.find("sp.in_o.w")->shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(to_f32(*back.find("sp.in_o.w"))[5], -6.5f);
  EXPECT_EQ(to_f64(*back.find("norm.var"))[1], -1e-300);
  EXPECT_EQ(to_i64(*back.find("opt.step"))[0], 42);
  EXPECT_EQ(back.find("opt.step")->numel(), 1);
  EXPECT_EQ(back.find("missing"), nullptr);
  // No temporary file is left next to it.
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
    EXPECT_EQ(e.path().string().find("dtppo_st_roundtrip.safetensors.tmp"), std::string::npos);
}

TEST(Safetensors, HeaderIsPaddedToEightBytes) {
  const auto bytes = serialize_safetensors(sample());
  std::uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  EXPECT_EQ(n % 8, 0u);
}

TEST(Safetensors, RejectsBadFilesWithOneLineErrors) {
  const auto good = serialize_safetensors(sample());
  EXPECT_NE(parse_error({1, 2, 3}).find("shorter than"), std::string::npos);
  auto truncated = good;
  truncated.resize(30);
  EXPECT_NE(parse_error(truncated).find("truncated"), std::string::npos);
  auto cut_data = good;
  cut_data.pop_back();
  EXPECT_NE(parse_error(cut_data).find("outside"), std::string::npos);
  auto absurd = good;
  absurd[7] = 0x7f;
  EXPECT_NE(parse_error(absurd).find("absurd"), std::string::npos);

  std::vector<std::uint8_t> b;
  set_header(b, "{not json");
  EXPECT_NE(parse_error(b).find("invalid safetensors JSON"), std::string::npos);
  set_header(b, R"({"t": {"dtype": "BF16", "shape": [1], "data_offsets": [0, 2]}})");
  EXPECT_NE(parse_error(b).find("unsupported dtype"), std::string::npos);
  set_header(b, R"({"t": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})");
  b.resize(b.size() + 8);
  EXPECT_NE(parse_error(b).find("shape needs 12"), std::string::npos);
  set_header(b, R"({"t": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 4]}})");
  EXPECT_NE(parse_error(b).find("bad shape"), std::string::npos);
  set_header(b, R"({"a": {"dtype": "U8", "shape": [4], "data_offsets": [0, 4]},
                    "b": {"dtype": "U8", "shape": [4], "data_offsets": [2, 6]}})");
  b.resize(b.size() + 8);
  EXPECT_NE(parse_error(b).find("overlap"), std::string::npos);
  for (const auto& msg : {parse_error({1}), parse_error(truncated)})
    EXPECT_EQ(msg.find('\n'), std::string::npos);
}

TEST(Safetensors, WriterRefusesInconsistentTensors) {
  auto f = sample();
  f.tensors[0].data.pop_back();
  EXPECT_THROW(serialize_safetensors(f), std::runtime_error);
  f = sample();
  f.tensors.push_back(f.tensors[0]);
  EXPECT_THROW(serialize_safetensors(f), std::runtime_error);
}

TEST(Safetensors, FailedWriteKeepsTheOldFile) {
  const auto dir = std::filesystem::temp_directory_path() / "dtppo_st_keep";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "ckpt.safetensors").string();
  write_safetensors(path, sample());
  auto bad = sample();
  bad.tensors[0].data.pop_back();
  EXPECT_THROW(write_safetensors(path, bad), std::runtime_error);
  EXPECT_EQ(read_safetensors(path).tensors.size(), 3u);
  EXPECT_THROW(write_safetensors((dir / "no/such/dir.safetensors").string(), sample()), std::runtime_error);
}
