// Helpers shared by the generator's translation units (header-only).
#pragma once

#include <casadi/casadi.hpp>
#include <pinocchio/autodiff/casadi.hpp>

#include "generator.hpp"


namespace tarek_gen {

using SX = casadi::SX;
using ADModel = pinocchio::ModelTpl<SX, 0, JointCollectionTpl>;
using ADData = pinocchio::DataTpl<SX, 0, JointCollectionTpl>;
using ADVector = Eigen::Matrix<SX, Eigen::Dynamic, 1>;

// A column of fresh symbols and the same symbols as an Eigen vector of SX.
struct Symbol {
  SX cs;
  ADVector eig;
  Symbol(const std::string & name, Eigen::Index n) : cs(SX::sym(name, n)), eig(n) {
    for (Eigen::Index i = 0; i < n; ++i) eig[i] = cs(i);
  }
};

inline SX to_sx(const Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic> & m) {
  SX out;
  pinocchio::casadi::copy(m, out);
  return out;
}

// The model cast to SX, with symbolic inertias when pi is given.
inline ADModel symbolic_model(const Model & model, const Symbol & pi) {
  ADModel ad = model.cast<SX>();
  for (pinocchio::JointIndex j = 1; j < (pinocchio::JointIndex)model.njoints; ++j) {
    Eigen::Matrix<SX, 10, 1> p = pi.eig.segment<10>(10 * (j - 1));
    ad.inertias[j] = pinocchio::InertiaTpl<SX>::FromDynamicParameters(p);
  }
  return ad;
}

inline void save(const casadi::Function & f, const std::string & folder) {
  f.save(folder + "/" + f.name() + ".casadi");
}

inline Eigen::Index n_parameters(const Model & model) { return 10 * (model.njoints - 1); }

}  // namespace tarek_gen
