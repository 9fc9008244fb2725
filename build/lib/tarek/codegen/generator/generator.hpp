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

// Functions of (q, v, tau, pi) / (q, v, a, pi) / (q, pi) with the inertial parameters pi
// (10 per joint body, Pinocchio's toDynamicParameters order) as a last symbolic argument:
// the model's own inertias do not enter, only its kinematics and gravity.
std::vector<casadi::Function> make_aba(const Model & model);   // aba_pi
std::vector<casadi::Function> make_rnea(const Model & model);  // rnea_pi, nle_pi
std::vector<casadi::Function> make_crba(const Model & model);  // crba_pi

}  // namespace tarek_gen
