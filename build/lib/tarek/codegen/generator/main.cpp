// Usage: tarek-dyngen MODEL.bin OUT_DIR
// MODEL.bin: a pinocchio::Model saved by Python's Model.saveToBinary (tarek builds it from the
// URDF with its locked joints and gravity). Writes OUT_DIR/<name>.casadi for every function.
#include "generator.hpp"

#include <pinocchio/serialization.hpp>

#include <iostream>

int main(int argc, char ** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " MODEL.bin OUT_DIR\n";
    return 2;
  }
  try {
    tarek_gen::Model model;
    model.loadFromBinary(argv[1]);
    if (model.nq != model.nv) {
      std::cerr << "model has nq != nv (continuous or free joints): not supported\n";
      return 2;
    }
    const std::string out = argv[2];
    for (auto make : {tarek_gen::make_aba, tarek_gen::make_rnea, tarek_gen::make_crba})
      for (const casadi::Function & f : make(model)) f.save(out + "/" + f.name() + ".casadi");
  } catch (const std::exception & e) {
    std::cerr << "tarek-dyngen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
