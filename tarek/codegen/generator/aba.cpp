#include "common.hpp"

#include <pinocchio/algorithm/aba.hpp>

namespace tarek_gen {

static casadi::Function aba_function(const Model & model, bool with_pi) {
  Symbol q("q", model.nq), v("v", model.nv), tau("tau", model.nv), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, with_pi ? &pi : nullptr);
  ADData data(ad);
  pinocchio::aba(ad, data, q.eig, v.eig, tau.eig, pinocchio::Convention::LOCAL);
  std::vector<SX> in = {q.cs, v.cs, tau.cs};
  std::vector<std::string> names = {"q", "v", "tau"};
  if (with_pi) { in.push_back(pi.cs); names.push_back("pi"); }
  return casadi::Function(with_pi ? "aba_pi" : "aba", in, {to_sx(data.ddq)}, names, {"a"});
}

std::vector<casadi::Function> make_aba(const Model & model) {
  return {aba_function(model, false), aba_function(model, true)};
}

}  // namespace tarek_gen
