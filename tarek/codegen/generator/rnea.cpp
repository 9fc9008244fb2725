#include "common.hpp"

#include <pinocchio/algorithm/rnea.hpp>

namespace tarek_gen {

static casadi::Function rnea_function(const Model & model, bool with_pi, bool nle) {
  Symbol q("q", model.nq), v("v", model.nv), a("a", model.nv), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, with_pi ? &pi : nullptr);
  ADData data(ad);
  std::vector<SX> in = {q.cs, v.cs};
  std::vector<std::string> names = {"q", "v"};
  SX out;
  if (nle) {
    out = to_sx(pinocchio::nonLinearEffects(ad, data, q.eig, v.eig));
  } else {
    out = to_sx(pinocchio::rnea(ad, data, q.eig, v.eig, a.eig));
    in.push_back(a.cs);
    names.push_back("a");
  }
  if (with_pi) { in.push_back(pi.cs); names.push_back("pi"); }
  std::string name = std::string(nle ? "nle" : "rnea") + (with_pi ? "_pi" : "");
  return casadi::Function(name, in, {out}, names, {nle ? "h" : "tau"});
}

std::vector<casadi::Function> make_rnea(const Model & model) {
  return {rnea_function(model, false, false), rnea_function(model, true, false),
          rnea_function(model, false, true), rnea_function(model, true, true)};
}

}  // namespace tarek_gen
