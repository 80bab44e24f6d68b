#include "schema_parts.h"

namespace dtppo::config {

void add_model_keys(Schema& s) {
  s.add("model.preset", Type::String, std::string("quick"), "model size preset: paper | quick | mcu");
}

}  // namespace dtppo::config
