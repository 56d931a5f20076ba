#include "rlg/fw/dynamic_lockin.hpp"

namespace rlg::fw {

void dynamic_lockin_init(DynamicLockinState& st) { st = DynamicLockinState{}; }

}  // namespace rlg::fw
