// Each stage declares its own config keys (one file per stage).
#pragma once

#include "config.h"

namespace dtppo::config {

void add_sim_keys(Schema& s);    // schema_sim.cpp
void add_model_keys(Schema& s);  // schema_model.cpp
void add_train_keys(Schema& s);  // schema_train.cpp

}  // namespace dtppo::config
