// The calibration suite of `colonsim verify` (solver/src/calibration/verify_calibration.cpp):
// each case names its reference (He, Bai & Zhou 2019 tangents, docs/reproduction.md "Tissue", and E
// = 6 (C10 + C01), the closed-form MR3 stress, the FE strip against docs/solver.md "Reference
// problems", QLV G(∞), the fit's recovered parameters) and must pass its tolerance.
#include <gtest/gtest.h>

#include "verification/expect_cases.hpp"

#include "colonsim/verify.hpp"

TEST(CalibrationVerification, EveryCasePassesItsTolerance) {
  const colonsim::VerifySuite* suite = nullptr;
  for (const auto& s : colonsim::verify_suites())
    if (s.module == "calibration") suite = &s;
  ASSERT_NE(suite, nullptr);
  const auto cases = suite->run();
  ASSERT_EQ(cases.size(), 11u);
  for (const auto& c : cases) EXPECT_FALSE(c.reference_source.empty()) << c.name;
  expect_all_cases_pass(cases);
}
