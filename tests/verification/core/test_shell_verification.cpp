// The "shell" suite of `colonsim verify`, one test per problem: every case must pass.
// References and their sources are in each case (solver/src/core/verify_core.cpp).
#include <gtest/gtest.h>

#include "core/verify_core.hpp"

namespace colonsim::core {
namespace {

void expect_all_pass(const std::vector<VerifyCase>& cases) {
  ASSERT_FALSE(cases.empty());
  for (const auto& c : cases) {
    EXPECT_TRUE(c.passed) << c.name << ": " << c.quantity << " = " << c.value << ", reference "
                          << c.reference << " (" << c.reference_source << "), error " << c.error
                          << " > tolerance " << c.tolerance;
    std::printf("%s %s value %.9g ref %.9g err %.3g tol %.3g\n", c.name.c_str(), c.quantity.c_str(),
                c.value, c.reference, c.error, c.tolerance);
  }
}

TEST(ShellVerification, UniaxialStripMatchesClosedFormWithin1e4) {
  expect_all_pass(verify_uniaxial_strip());
}
TEST(ShellVerification, EquibiaxialSheetMatchesClosedFormWithin1e4) {
  expect_all_pass(verify_equibiaxial_sheet());
}
TEST(ShellVerification, PatchTestOnDistortedMeshIsExactToRoundOff) {
  expect_all_pass(verify_patch_test());
}
TEST(ShellVerification, BendingPatchTestWithPoissonIsExact) {
  expect_all_pass(verify_bending_patch_test());
}
TEST(ShellVerification, PureBendingHalfStripCantileverWithPoissonMatchesClosedForm) {
  expect_all_pass(verify_cantilever_poisson());
}
TEST(ShellVerification, CantileverTipLoadRichardsonMatchesEulerBernoulliWithin1Percent) {
  expect_all_pass(verify_cantilever_tip_load());
}
TEST(ShellVerification, EndMomentRollsCantileverIntoFullCircleWithin1Percent) {
  expect_all_pass(verify_cantilever_end_moment());
}
TEST(ShellVerification, ScordelisLoRoofRichardsonExtrapolatedDeflectionWithin1p5Percent) {
  expect_all_pass(verify_scordelis_lo());
}
TEST(ShellVerification, TubeInflationStretchMatchesThinMembraneClosedFormWithin0p1Percent) {
  expect_all_pass(verify_tube_inflation());
}
TEST(ShellVerification, UndampedFreeVibrationBalanceErrorBelowHalfPercentAndConvergesInDt) {
  expect_all_pass(verify_free_vibration());
}
TEST(ShellVerification, TubeUnderSuddenPressurePeriodAndPeakTimeWithin2Percent) {
  expect_all_pass(verify_tube_sudden_pressure());
}
TEST(ShellVerification, InflationErrorConvergesAtSecondOrderOnBothMeshPairs) {
  expect_all_pass(verify_mesh_convergence());
}
TEST(ShellVerification, OneAndTwoThreadsGiveIdenticalResults) {
  expect_all_pass(verify_thread_independence());
}

}  // namespace
}  // namespace colonsim::core
