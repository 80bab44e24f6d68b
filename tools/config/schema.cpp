#include "schema_parts.h"

namespace dtppo::config {

Schema toolkit_schema() {
  Schema s;
  s.add("seed", Type::Int, std::int64_t{1}, "master random seed");
  s.add("threads", Type::Int, std::int64_t{2}, "worker threads (rollouts, learner)");
  s.add("run.dir", Type::String, std::string("runs/default"), "output directory of a run");
  add_sim_keys(s);
  add_model_keys(s);
  add_train_keys(s);
  return s;
}

}  // namespace dtppo::config
