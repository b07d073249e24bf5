#include <cmath>
#include <limits>

#include "colonsim/verify.hpp"

namespace colonsim {

// Each module's suite. Declared here, defined in the module's own verify_*.cpp.
// Add a module by adding one line to the list below.
std::vector<VerifyCase> verify_calibration();
std::vector<VerifyCase> verify_shell();
std::vector<VerifyCase> verify_rod();
std::vector<VerifyCase> verify_contact();
std::vector<VerifyCase> verify_energy();

const std::vector<VerifySuite>& verify_suites() {
  static const std::vector<VerifySuite> kSuites = {
      {"calibration", verify_calibration}, {"shell", verify_shell},   {"rod", verify_rod},
      {"contact", verify_contact},         {"energy", verify_energy},
  };
  return kSuites;
}

VerifyCase make_case(std::string name, std::string quantity, double value, double reference,
                     std::string reference_source, double tolerance) {
  VerifyCase c;
  c.name = std::move(name);
  c.quantity = std::move(quantity);
  c.value = value;
  c.reference = reference;
  c.reference_source = std::move(reference_source);
  c.tolerance = tolerance;
  const double scale = std::abs(reference) > 0.0 ? std::abs(reference) : 1.0;
  c.error = std::isfinite(value) ? std::abs(value - reference) / scale
                                 : std::numeric_limits<double>::infinity();
  c.passed = c.error <= tolerance;
  return c;
}

}  // namespace colonsim
