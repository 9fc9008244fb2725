// tarek's dynamics generator: Pinocchio's algorithms on casadi::SX, saved as CasADi Functions.
// main.cpp reads the model (Pinocchio's serialization, on double: no CasADi); aba.cpp, rnea.cpp and
// crba.cpp each build and save one algorithm family on SX (common.hpp): the four compile in parallel.
#pragma once

#include "joints.hpp"

#include <string>

namespace tarek_gen {

// The model in tarek's joint collection (joints.hpp): the algorithms visit its 8 joint types only.
using Model = pinocchio::ModelTpl<double, 0, JointCollectionTpl>;

// Each writes FOLDER/<name>.casadi for its functions of (q, v, tau, pi) / (q, v, a, pi) / (q, pi),
// with the inertial parameters pi (10 per joint body, Pinocchio's toDynamicParameters order) as a
// last symbolic argument: the model's own inertias do not enter, only its kinematics and gravity.
void save_aba(const Model & model, const std::string & folder);   // aba_pi
void save_rnea(const Model & model, const std::string & folder);  // rnea_pi, nle_pi
void save_crba(const Model & model, const std::string & folder);  // crba_pi

}  // namespace tarek_gen
