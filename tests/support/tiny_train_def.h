// The smallest PPO co-training setting the trainer tests run: two small maps of 2 drones, 1.5 s
// episodes at 12 Hz, the mcu model, a few updates on one thread. Tests change what they are about.
#pragma once

#include "model/model_config.h"
#include "ppo/train_def.h"

namespace dtppo_test {

inline dtppo::ppo::TrainDef tiny_train_def() {
  dtppo::ppo::TrainDef d;
  d.sim.flight.rates.decision_hz = 12;
  d.sim.flight.speed_limit = 1.0;
  d.sim.episode.max_seconds = 1.5;  // 18 decision steps
  d.map_base.arena = {6, 6, 3};
  d.map_base.drones = 2;
  d.maps = {"I-10", "II-25"};
  d.model = dtppo::trainer::model_preset("mcu");
  d.ppo.epochs = 2;
  d.ppo.minibatches = 2;
  d.total_updates = 3;
  d.threads = 1;
  d.seed = 5;
  return d;
}

}  // namespace dtppo_test
