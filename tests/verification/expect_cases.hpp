#pragma once
// Shared by the verification tests: every case must pass its own tolerance.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "colonsim/verify.hpp"

inline void expect_all_cases_pass(const std::vector<colonsim::VerifyCase>& cases) {
  for (const auto& c : cases) {
    EXPECT_TRUE(c.passed) << c.name << ": value " << c.value << " reference " << c.reference
                          << " error " << c.error << " tolerance " << c.tolerance << " ("
                          << c.reference_source << ")";
    std::printf("%-48s value %.6g ref %.6g err %.3g\n", c.name.c_str(), c.value, c.reference,
                c.error);
  }
}
