#include "policy_contract.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "command.h"
#include "dtppo/formats/blob.h"
#include "dtppo/formats/host/blob_writer.h"
#include "sim/observation_layout.h"
#include "sim/world_model.h"

namespace dtppo::cli {

namespace {

std::string num(double v) {
  std::ostringstream o;
  o.precision(9);
  o << v;
  return o.str();
}

[[noreturn]] void mismatch(const std::string& what, const std::string& key, const std::string& here,
                           const std::string& trained) {
  throw UsageError(what + ": " + key + " is " + here + " here, the policy was trained with " + trained +
                   " (fly it with the settings it was trained for: the run's config.yaml)");
}

}  // namespace

formats::BlobBundle check_blob_contract(const std::vector<std::uint8_t>& blob, const sim::SimDef& sim,
                                        const std::string& what, bool check_mapping) {
  const formats::AlignedBlob a = formats::aligned_copy(blob.data(), blob.size());
  formats::BlobView v;
  if (const int rc = v.open(a.data(), a.size); rc != DTPPO_FMT_OK)
    throw UsageError(what + ": not a valid policy blob: " + dtppo_fmt_strerror(rc));
  const formats::BlobBundle& b = v.bundle();
  if (b.obs_layout_version != formats::kObsLayoutVersion)
    throw UsageError(what + ": its observation layout is version " + std::to_string(b.obs_layout_version) +
                     ", the sim feeds version " + std::to_string(formats::kObsLayoutVersion));
  const double hz = sim.flight.rates.decision_hz;
  if (static_cast<std::uint32_t>(std::lround(hz * 1000.0)) != b.decision_mhz)
    mismatch(what, "sim.decision_hz", num(hz), num(b.decision_mhz / 1000.0));
  // The bundle stores the speed limit as a float: compare at float precision.
  if (static_cast<float>(sim.flight.speed_limit) != b.speed_limit)
    mismatch(what, "sim.speed_limit", num(sim.flight.speed_limit), num(b.speed_limit));
  if (check_mapping && b.action_mapping != static_cast<std::uint32_t>(sim.flight.action_mapping))
    mismatch(what, "sim.action_mapping", sim::action_mapping_name(sim.flight.action_mapping),
             sim::action_mapping_name(static_cast<sim::ActionMapping>(b.action_mapping)));
  // A policy trained behind the range shield leans on it: the blob says so, the flight must have it
  // (in the sim's flight stack, or in the firmware, which runs the blob's own).
  if (b.shield == DTPPO_SHIELD_RANGE && !sim.shield.enabled)
    mismatch(what, "sim.shield.enabled", "false", "true");
  // Its rays must point where they pointed in training (the blob's shield records them).
  if (const float* rays = v.find_f32(formats::kShieldRaysName); b.shield == DTPPO_SHIELD_RANGE && rays) {
    const auto dirs = sim::ray_directions(sim.sensing);
    const std::size_t n = v.config().obs_dim - DTPPO_OBS_RANGE_SCAN;
    bool same = dirs.size() == n;
    for (std::size_t k = 0; same && k < n; ++k)
      for (int c = 0; c < 3; ++c) same = same && std::fabs(dirs[k][c] - rays[3 * k + c]) < 1e-6;
    if (!same) mismatch(what, "sim.sensing (ray directions)", "other directions", "the blob's shield.rays");
  }
  // The firmware flies the blob's own shield parameters: a sim flying other ones would measure another
  // flight stack (compared at float precision, as the blob stores them).
  const float* p = v.find_f32(formats::kShieldParamsName);
  if (b.shield == DTPPO_SHIELD_RANGE && sim.shield.enabled && p != nullptr) {
    const sim::RangeShieldDef& s = sim.shield;
    const float face = v.shield_face_tolerance();
    const std::pair<const char*, std::pair<double, float>> params[] = {
        {"sim.shield.obstacle_margin", {s.obstacle_margin, p[0]}},
        {"sim.shield.drone_margin", {s.drone_margin, p[1]}},
        {"sim.shield.brake_accel", {s.brake_accel, p[2]}},
        {"sim.shield.reaction_time", {s.reaction_time, p[3]}},
        {"sim.shield.lag", {s.lag, p[4]}},
        {"sim.shield.face_tolerance", {s.face_tolerance, face}},
        {"sim.shield.circle_tolerance", {s.circle_tolerance, v.shield_circle_tolerance()}}};
    for (const auto& [key, vals] : params)
      if (static_cast<float>(vals.first) != vals.second)
        mismatch(what, key, num(vals.first), num(vals.second));
  }
  const int od = sim::obs_dim(sim.sensing.rays());
  if (static_cast<int>(v.config().obs_dim) != od)
    mismatch(what, "sim.sensing (rays)",
             std::to_string(sim.sensing.rays()) + " rays (obs_dim " + std::to_string(od) + ")",
             "obs_dim " + std::to_string(v.config().obs_dim));
  return b;
}

const std::vector<std::string>& contract_keys() {
  static const std::vector<std::string> kKeys = {"sim.decision_hz",
                                                 "sim.speed_limit",
                                                 "sim.action_mapping",
                                                 "sim.sensing.horizontal_rays",
                                                 "sim.sensing.vertical_rays",
                                                 "sim.sensing.ray_range",
                                                 "sim.sensing.ray_tilt",
                                                 "sim.sensing.neighbour_range",
                                                 "sim.arena.size",
                                                 "sim.physics_hz",
                                                 "sim.ctrl_hz"};
  return kKeys;
}

void check_training_config(const std::string& training_config_json, const config::Config& flight,
                           const std::string& what) {
  if (training_config_json.empty()) return;
  config::Config trained(config::toolkit_schema());
  trained.merge_yaml(training_config_json, what);
  const auto a = nlohmann::json::parse(trained.to_json()), b = nlohmann::json::parse(flight.to_json());
  for (const auto& key : contract_keys()) {
    if (!a.contains(key) || !b.contains(key) || a.at(key) == b.at(key)) continue;
    mismatch(what, key, b.at(key).dump(), a.at(key).dump());
  }
  // A policy trained behind the range shield leans on it (quick's, flown without it, crashes on 45-92%
  // of the unseen maps' flights): refuse that. A policy trained without it may fly behind it.
  const std::string shield = "sim.shield.enabled";
  const bool trained_behind = a.contains(shield) && a.at(shield).is_boolean() && a.at(shield).get<bool>();
  const bool flown_behind = !b.contains(shield) || !b.at(shield).is_boolean() || b.at(shield).get<bool>();
  if (trained_behind && !flown_behind) mismatch(what, shield, std::string("false"), std::string("true"));
}

}  // namespace dtppo::cli
