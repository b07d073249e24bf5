// Contact verification cases (colonsim verify --module contact) must each pass their tolerance.
#include <gtest/gtest.h>

#include "verification/expect_cases.hpp"

#include "colonsim/contact.hpp"

TEST(ContactVerification, ForceBalanceDepthFrictionLawsAndStableStepWithinTolerance) {
  const auto cases = colonsim::contact::verify_cases();
  ASSERT_EQ(cases.size(), 10u);
  expect_all_cases_pass(cases);
}
