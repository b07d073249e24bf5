// Rod verification cases (colonsim verify --module rod) must each pass their tolerance.
#include <gtest/gtest.h>

#include "verification/expect_cases.hpp"

#include "colonsim/rod.hpp"

TEST(RodVerification, BucklingElasticaAndWaveSpeedWithinTolerance) {
  const auto cases = colonsim::rod::verify_cases();
  ASSERT_EQ(cases.size(), 6u);
  expect_all_cases_pass(cases);
}
