#include "common.hpp"

#include <pinocchio/algorithm/aba.hpp>

namespace tarek_gen {

void save_aba(const Model & model, const std::string & folder) {
  Symbol q("q", model.nq), v("v", model.nv), tau("tau", model.nv), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, pi);
  ADData data(ad);
  pinocchio::aba(ad, data, q.eig, v.eig, tau.eig, pinocchio::Convention::LOCAL);
  save(casadi::Function("aba_pi", {q.cs, v.cs, tau.cs, pi.cs}, {to_sx(data.ddq)}, {"q", "v", "tau", "pi"}, {"a"}), folder);
}

}  // namespace tarek_gen
