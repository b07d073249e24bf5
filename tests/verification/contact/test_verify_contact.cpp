// Contact verification cases (colonsim verify --module contact) must each pass their tolerance.
#include <gtest/gtest.h>

#include "colonsim/contact.hpp"

TEST(ContactVerification, ForceBalanceFrictionAndStableStepWithinTolerance) {
  const auto cases = colonsim::contact::verify_cases();
  ASSERT_EQ(cases.size(), 4u);
  for (const auto& c : cases) {
    EXPECT_TRUE(c.passed) << c.name << ": value " << c.value << " reference " << c.reference
                          << " error " << c.error << " tolerance " << c.tolerance << " ("
                          << c.reference_source << ")";
    std::printf("%-48s value %.6g ref %.6g err %.3g\n", c.name.c_str(), c.value, c.reference,
                c.error);
  }
}
