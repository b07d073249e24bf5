// Rod verification cases (colonsim verify --module rod) must each pass their tolerance.
#include <gtest/gtest.h>

#include "colonsim/rod.hpp"

TEST(RodVerification, BucklingElasticaAndWaveSpeedWithinTolerance) {
  const auto cases = colonsim::rod::verify_cases();
  ASSERT_EQ(cases.size(), 6u);
  for (const auto& c : cases) {
    EXPECT_TRUE(c.passed) << c.name << ": value " << c.value << " reference " << c.reference
                          << " error " << c.error << " tolerance " << c.tolerance << " ("
                          << c.reference_source << ")";
    std::printf("%-48s value %.6g ref %.6g err %.3g\n", c.name.c_str(), c.value, c.reference,
                c.error);
  }
}
