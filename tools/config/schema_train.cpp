#include "schema_parts.h"

namespace dtppo::config {

void add_train_keys(Schema& s) {
  s.add("train.maps", Type::StringList, std::vector<std::string>{}, "training map presets (co-training set)");
}

}  // namespace dtppo::config
