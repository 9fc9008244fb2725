#include "common.hpp"

#include <pinocchio/algorithm/crba.hpp>

namespace tarek_gen {

void save_crba(const Model & model, const std::string & folder) {
  Symbol q("q", model.nq), pi("pi", n_parameters(model));
  ADModel ad = symbolic_model(model, pi);
  ADData data(ad);
  pinocchio::crba(ad, data, q.eig, pinocchio::Convention::LOCAL);
  // crba fills the upper triangle only.
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  save(casadi::Function("crba_pi", {q.cs, pi.cs}, {to_sx(data.M)}, {"q", "pi"}, {"M"}), folder);
}

}  // namespace tarek_gen
