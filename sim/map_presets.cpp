#include "sim/map_presets.h"

#include <stdexcept>

namespace dtppo::sim {
namespace {

struct TunedPreset {
  const char* name;
  ObstacleGenDef gen;
};

// `dtppo tune map` output (docs/TUNE.md) for the default geometry. Do not edit by
// hand: rerun `dtppo tune map --cpp` and paste.
const std::vector<TunedPreset>& tuned_table() {
  // clang-format off
  static const std::vector<TunedPreset> table = {
      // TUNED-TABLE-BEGIN
      {"I-10", {6, 0, 0.46987229361340788, 0.98587453588972773, 0.29999999999999999, 1}},
      {"I-25", {12, 0, 0.68023635436802787, 0.97474994133941151, 0.29999999999999999, 1}},
      {"I-50", {24, 0, 0.74689165887252873, 0.89478541525927502, 0.29999999999999999, 1}},
      {"II-10", {7, 0, 0.51994095379261041, 0.94106649355240202, 0.29999999999999999, 1}},
      {"II-25", {19, 0, 0.45036577724924259, 0.99687003070400149, 0.29999999999999999, 1}},
      {"II-50", {25, 0, 0.81329790129049406, 0.99876468994017653, 0.29999999999999999, 1}},
      {"III-10", {15, 0, 0.44813072898256451, 0.94399564163071059, 0.30117643851379111, 0.95637861550369452}},
      {"III-25", {15, 9, 0.64007404745789509, 1, 0.39449247967981527, 0.99348750979812772}},
      {"III-50", {24, 16, 0.88631833578790375, 0.99793106583576074, 0.20236363582251191, 0.50379491308359781}},
      {"I-10-test", {7, 0, 0.40538028861594239, 0.92249816329757783, 0.29999999999999999, 1}},
      {"I-50-test", {19, 0, 0.87827168051020865, 0.97827168051020863, 0.29999999999999999, 1}},
      {"II-10-test", {7, 0, 0.53779869019782101, 0.97655499003654189, 0.29999999999999999, 1}},
      {"II-50-test", {24, 0, 0.88195110030868717, 0.98195110030868715, 0.29999999999999999, 1}},
      {"III-10-test", {11, 1, 0.45152731834325011, 1, 0.30391333319785452, 0.99964057751183111}},
      {"III-50-test", {24, 11, 0.90000000000000002, 1, 0.59083562856942884, 1}},
      // TUNED-TABLE-END
  };
  // clang-format on
  return table;
}

}  // namespace

const ObstacleGenDef* tuned_obstacle_gen(const std::string& name) {
  for (const auto& t : tuned_table())
    if (name == t.name) return &t.gen;
  return nullptr;
}

bool has_tuned_geometry(const MapDef& base) {
  const MapDef t = DefaultMapDef();
  return base.arena.size_x == t.arena.size_x && base.arena.size_y == t.arena.size_y &&
         base.arena.size_z == t.arena.size_z && base.cell_size == t.cell_size && base.corridor == t.corridor;
}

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
  if (base.gen.count == 0 && has_tuned_geometry(base))
    if (const ObstacleGenDef* t = tuned_obstacle_gen(name)) d.gen = *t;
  return d;
}

}  // namespace dtppo::sim
