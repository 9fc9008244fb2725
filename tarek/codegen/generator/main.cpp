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
    pinocchio::Model loaded;
    loaded.loadFromBinary(argv[1]);
    if (loaded.nq != loaded.nv) {
      std::cerr << "model has nq != nv (continuous or free joints): not supported\n";
      return 2;
    }
    tarek_gen::Model model;
    try {
      model = loaded;  // into tarek's joint collection: throws for a joint type it does not hold
    } catch (const std::invalid_argument & e) {
      std::cerr << "tarek-dyngen: only revolute and prismatic joints are supported: " << e.what();
      return 2;
    }
    const std::string out = argv[2];
    for (auto save : {tarek_gen::save_aba, tarek_gen::save_rnea, tarek_gen::save_crba}) save(model, out);
  } catch (const std::exception & e) {
    std::cerr << "tarek-dyngen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
