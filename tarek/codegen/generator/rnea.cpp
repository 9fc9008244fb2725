#include "common.hpp"

#include <pinocchio/algorithm/rnea.hpp>

namespace tarek_gen {

static casadi::Function rnea_function(const Model & model, bool nle) {
  Symbol q("q", model.nq), v("v", model.nv), a("a", model.nv), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, pi);
  ADData data(ad);
  if (nle)
    return casadi::Function("nle_pi", {q.cs, v.cs, pi.cs}, {to_sx(pinocchio::nonLinearEffects(ad, data, q.eig, v.eig))},
                            {"q", "v", "pi"}, {"h"});
  return casadi::Function("rnea_pi", {q.cs, v.cs, a.cs, pi.cs}, {to_sx(pinocchio::rnea(ad, data, q.eig, v.eig, a.eig))},
                          {"q", "v", "a", "pi"}, {"tau"});
}

void save_rnea(const Model & model, const std::string & folder) {
  save(rnea_function(model, false), folder);
  save(rnea_function(model, true), folder);
}

}  // namespace tarek_gen
