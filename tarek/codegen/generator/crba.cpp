#include "common.hpp"

#include <pinocchio/algorithm/crba.hpp>

namespace tarek_gen {

static casadi::Function crba_function(const Model & model, bool with_pi) {
  Symbol q("q", model.nq), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, with_pi ? &pi : nullptr);
  ADData data(ad);
  pinocchio::crba(ad, data, q.eig, pinocchio::Convention::LOCAL);
  // crba fills the upper triangle only.
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  std::vector<SX> in = {q.cs};
  std::vector<std::string> names = {"q"};
  if (with_pi) { in.push_back(pi.cs); names.push_back("pi"); }
  return casadi::Function(with_pi ? "crba_pi" : "crba", in, {to_sx(data.M)}, names, {"M"});
}

std::vector<casadi::Function> make_crba(const Model & model) {
  return {crba_function(model, false), crba_function(model, true)};
}

}  // namespace tarek_gen
