// Maps a resolved config onto ppo::TrainDef (model.*, sim.*, train.*, ppo.*).
#pragma once

#include "config/config.h"
#include "ddpg/ddpg_def.h"
#include "model/model_config.h"
#include "ppo/train_def.h"

namespace dtppo::cli {

// model.preset, then every model.<field> key the config sets; obs_dim follows
// the sim's ray count unless model.obs_dim is set.
trainer::ModelConfig model_config_from_config(const config::Config& cfg);

ppo::TrainDef train_def_from_config(const config::Config& cfg);

// The training algorithm (`algo`): "ppo" or "maddpg"; anything else is a UsageError.
std::string train_algo(const config::Config& cfg);
// The maddpg.* keys (validated).
ddpg::DdpgDef ddpg_def_from_config(const config::Config& cfg);

}  // namespace dtppo::cli
