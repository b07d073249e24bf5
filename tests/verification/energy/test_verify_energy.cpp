// Energy-report verification cases (colonsim verify --module energy) must each pass their
// tolerance: every term of the energy report against a closed form or an independent estimate.
#include <gtest/gtest.h>

#include "verification/expect_cases.hpp"

#include "colonsim/verify.hpp"

TEST(EnergyVerification, EachTermMatchesItsClosedFormOrIndependentEstimate) {
  std::vector<colonsim::VerifyCase> cases;
  for (const auto& suite : colonsim::verify_suites())
    if (suite.module == "energy") cases = suite.run();
  ASSERT_EQ(cases.size(), 12u);
  expect_all_cases_pass(cases);
}
