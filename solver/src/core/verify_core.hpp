#pragma once
// Verification problems of the solver core (docs/solver.md, "Verification"). Each returns
// cases with their reference and its source. Private to solver/ and the tests.
#include <vector>

#include "colonsim/verify.hpp"

namespace colonsim::core {

std::vector<VerifyCase> verify_uniaxial_strip();         ///< case 1
std::vector<VerifyCase> verify_equibiaxial_sheet();      ///< case 2
std::vector<VerifyCase> verify_patch_test();             ///< case 3
std::vector<VerifyCase> verify_bending_patch_test();     ///< case 3b (nu 0.3, 0.5)
std::vector<VerifyCase> verify_cantilever_tip_load();    ///< case 4a
std::vector<VerifyCase> verify_cantilever_poisson();     ///< case 4c (nu 0.3, 0.5)
std::vector<VerifyCase> verify_cantilever_end_moment();  ///< case 4b
std::vector<VerifyCase> verify_scordelis_lo();           ///< case 5
std::vector<VerifyCase> verify_tube_inflation();         ///< case 6
std::vector<VerifyCase> verify_free_vibration();         ///< case 7
std::vector<VerifyCase> verify_tube_sudden_pressure();   ///< case 7b (tube, docs/solver.md)
std::vector<VerifyCase> verify_mesh_convergence();       ///< case 8
std::vector<VerifyCase> verify_thread_independence();    ///< case 9
/// All of the above, in order (the "shell" suite of `colonsim verify`).
std::vector<VerifyCase> verify_all();

}  // namespace colonsim::core
