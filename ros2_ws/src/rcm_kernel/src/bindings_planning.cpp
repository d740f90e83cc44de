// Bindings of the planning loops and post-processing (phase 2).
#include "arrays.hpp"

namespace rcm::py {

void bind_planning(nb::module_&) {}

}  // namespace rcm::py
