#include "sim/map_presets.h"

#include <stdexcept>

namespace dtppo::sim {

std::vector<std::string> training_map_names() {
  std::vector<std::string> out;
  for (const char* s : {"I", "II", "III"})
    for (const char* d : {"10", "25", "50"}) out.push_back(std::string(s) + "-" + d);
  return out;
}

std::vector<std::string> test_map_names() {
  std::vector<std::string> out;
  for (const char* s : {"I", "II", "III"})
    for (const char* d : {"10", "50"}) out.push_back(std::string(s) + "-" + d + "-test");
  return out;
}

MapDef preset_map(const std::string& name, const MapDef& base) {
  const auto bad = [&] {
    return std::invalid_argument("unknown map '" + name +
                                 "' (expected <I|II|III>-<density 0..60>[-test], e.g. II-25 or III-50-test)");
  };
  const size_t dash = name.find('-');
  if (dash == std::string::npos) throw bad();
  const std::string scene = name.substr(0, dash);
  std::string rest = name.substr(dash + 1);
  bool test = false;
  if (rest.size() > 5 && rest.compare(rest.size() - 5, 5, "-test") == 0) {
    test = true;
    rest.resize(rest.size() - 5);
  }
  if (rest.empty() || rest.size() > 2 || rest.find_first_not_of("0123456789") != std::string::npos)
    throw bad();
  const int density = std::stoi(rest);
  if (density > 60) throw bad();
  MapDef d = base;
  if (scene == "I")
    d.scene = Scene::I;
  else if (scene == "II")
    d.scene = Scene::II;
  else if (scene == "III")
    d.scene = Scene::III;
  else
    throw bad();
  d.density_pct = density;
  d.seed = static_cast<std::uint64_t>((test ? 100000 : 0) + 100 * static_cast<int>(d.scene) + density);
  return d;
}

}  // namespace dtppo::sim
