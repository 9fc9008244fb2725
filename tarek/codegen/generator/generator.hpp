// tarek's dynamics generator: Pinocchio's algorithms on casadi::SX, saved as CasADi Functions.
// One translation unit per algorithm family so that they compile in parallel.
#pragma once

#include <casadi/casadi.hpp>
#include <pinocchio/autodiff/casadi.hpp>
#include <pinocchio/multibody.hpp>

#include <string>
#include <vector>

namespace tarek_gen {

using Model = pinocchio::Model;

// Functions of (q, v, tau) / (q, v, a) / (q) with the model's own inertias, and the same
// with the inertial parameters pi (10 per joint body, Pinocchio's toDynamicParameters order)
// as a last symbolic argument (suffix _pi).
std::vector<casadi::Function> make_aba(const Model & model);   // aba, aba_pi
std::vector<casadi::Function> make_rnea(const Model & model);  // rnea, rnea_pi, nle, nle_pi
std::vector<casadi::Function> make_crba(const Model & model);  // crba, crba_pi

}  // namespace tarek_gen
