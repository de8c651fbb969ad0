#pragma once
// The damping-restitution map of the non-linear Hertz dashpot. With gamma_n = alpha sqrt(m K) delta^(1/4)
// the binary impact m delta'' = -K delta^1.5 - alpha sqrt(m K) delta^(1/4) delta' is self-similar:
// scaled by delta* = (m v0^2 / K)^(2/5) and t* = delta*/v0 it becomes
//     u'' = -u^(3/2) - alpha u^(1/4) u',  u(0) = 0, u'(0) = 1,
// so the coefficient of restitution depends on alpha alone (Tsuji 1992). We integrate that ODE
// and invert e(alpha) by bisection, so the requested e is produced exactly (for either tension rule).
#include <sandshot/contact/hertz_mindlin.hpp>

namespace sandshot::contact {

// Coefficient of restitution produced by damping coefficient alpha (>= 0).
double restitution_of_damping(double alpha, Tension tension);
// The alpha that produces restitution e in (0, 1]; e = 1 gives 0.
double damping_for_restitution(double e, Tension tension);
// Scaled contact duration (in units of t*) for alpha, to size time steps.
double scaled_contact_duration(double alpha, Tension tension);

}  // namespace sandshot::contact
