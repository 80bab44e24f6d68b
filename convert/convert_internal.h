// What the converter's files share (convert/): not part of convert.h's interface.
#pragma once

#include <string>
#include <vector>

#include "convert.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats::conv {

inline std::string shape_str(const std::vector<std::int64_t>& s) {
  std::string r = "[";
  for (std::size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}

inline std::string spec_shape_str(const TensorSpec& s) {
  return shape_str(std::vector<std::int64_t>(s.shape, s.shape + s.ndim));
}

// Calibration inputs must be able to describe real flights (calibration.cpp); throws naming the problem.
void validate_calib(const CalibData& d);

// The fixed-point blob of a float32 conversion, quantised and measured over the calibration data
// (quantize.cpp).
ConvertResult convert_fixed(const ConvertResult& f32, const BlobContents& bc, const CalibData& calib,
                            const ConvertOptions& opt);

}  // namespace dtppo::formats::conv
