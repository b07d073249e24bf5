#pragma once
// Verification problems as data: each case names its reference and the reference's source.
// `colonsim verify` prints them; CTest (label "verification") asserts each one passes.
#include <functional>
#include <string>
#include <vector>

namespace colonsim {

struct VerifyCase {
  std::string name;              ///< e.g. "uniaxial_strip_lambda_1.6"
  std::string quantity;          ///< what was measured, with its unit, e.g. "force_n"
  double value = 0.0;            ///< our result
  double reference = 0.0;        ///< the reference value
  std::string reference_source;  ///< where the reference comes from (paper, equation, closed form)
  double error = 0.0;            ///< relative error |value-reference|/|reference| unless noted
  double tolerance = 0.0;        ///< pass when error <= tolerance
  bool passed = false;
};

/// A named group of verification cases (one per solver module).
struct VerifySuite {
  std::string module;  ///< e.g. "shell", "rod", "contact"
  std::function<std::vector<VerifyCase>()> run;
};

/// Every registered suite, in a fixed order. Modules add themselves in verify_registry.cpp.
const std::vector<VerifySuite>& verify_suites();

/// Fills error and passed from value, reference and tolerance (relative error).
VerifyCase make_case(std::string name, std::string quantity, double value, double reference,
                     std::string reference_source, double tolerance);

}  // namespace colonsim
