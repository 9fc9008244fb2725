#include "common.hpp"

#include <pinocchio/algorithm/aba.hpp>

namespace tarek_gen {

std::vector<casadi::Function> make_aba(const Model & model) {
  Symbol q("q", model.nq), v("v", model.nv), tau("tau", model.nv), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, pi);
  ADData data(ad);
  pinocchio::aba(ad, data, q.eig, v.eig, tau.eig, pinocchio::Convention::LOCAL);
  return {casadi::Function("aba_pi", {q.cs, v.cs, tau.cs, pi.cs}, {to_sx(data.ddq)}, {"q", "v", "tau", "pi"}, {"a"})};
}

}  // namespace tarek_gen
