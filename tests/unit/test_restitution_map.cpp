#include <sandshot/contact/restitution_map.hpp>

#include <gtest/gtest.h>

using namespace sandshot::contact;

// The map inverts e(alpha) of the scaled Hertz-dashpot impact; the undamped impact lasts
// 3.2181 t* (Hertz: t_c = 2.94326 delta_max / v0 with delta_max = (5/4)^(2/5) delta*).
TEST(RestitutionMap, UndampedDurationMatchesHertz) {
  const double expected = 2.94326 * std::pow(1.25, 0.4);
  EXPECT_NEAR(scaled_contact_duration(0.0, Tension::allowed), expected, 1e-4 * expected);
  EXPECT_NEAR(restitution_of_damping(0.0, Tension::allowed), 1.0, 1e-6);
}

TEST(RestitutionMap, InverseReproducesRequestedRestitution) {
  for (Tension t : {Tension::allowed, Tension::clipped}) {
    for (double e : {0.01, 0.3, 0.5, 0.9}) {
      const double alpha = damping_for_restitution(e, t);
      EXPECT_NEAR(restitution_of_damping(alpha, t), e, 1e-9) << "e=" << e;
    }
  }
}

TEST(RestitutionMap, ClippingNeedsMoreDampingForTheSameRestitution) {
  for (double e : {0.01, 0.3, 0.5, 0.9})
    EXPECT_GT(damping_for_restitution(e, Tension::clipped), damping_for_restitution(e, Tension::allowed));
}

TEST(RestitutionMap, RejectsRestitutionOutsideUnitInterval) {
  EXPECT_THROW(damping_for_restitution(0.0, Tension::allowed), std::invalid_argument);
  EXPECT_THROW(damping_for_restitution(1.2, Tension::allowed), std::invalid_argument);
}
