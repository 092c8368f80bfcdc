// Energy report helpers.
#include "sigran/energy/energy.hpp"

#include <cmath>

namespace sigran {

double EnergyReport::relative_closure_error() const {
  double scale = std::fabs(input());
  if (scale == 0.0) scale = initial.kinetic() + initial.elastic();
  return scale > 0.0 ? closure_error() / scale : 0.0;
}

}  // namespace sigran
