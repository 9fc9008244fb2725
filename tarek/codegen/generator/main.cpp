// Usage: tarek-dyngen MODEL.txt OUT_DIR
// MODEL.txt: what the dynamics depend on of a pin.Model (tarek builds it from the URDF with its
// locked joints and gravity), written by generator.py with every number as a C99 hexadecimal float
// (exact): a line "gravity LX LY LZ AX AY AZ", then one line per joint, in the model's order,
// "joint PARENT TYPE AXIS(3) ROTATION(9, row-major) TRANSLATION(3) ARMATURE", TYPE a Pinocchio
// shortname. The model is built here with Pinocchio's addJoint in tarek's joint collection: reading
// Pinocchio's binary serialization instead instantiates it for all 25 joint types, as long to
// compile as one algorithm. Writes OUT_DIR/<name>.casadi for every function.
#include "generator.hpp"

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <stdexcept>

namespace {

using tarek_gen::Model;
typedef tarek_gen::JointCollectionTpl<double, 0> Joints;

double number(std::istream & in) {
  std::string word;
  if (!(in >> word)) throw std::runtime_error("model file: a number is missing");
  char * end = nullptr;
  const double value = std::strtod(word.c_str(), &end);
  if (end == word.c_str() || *end != '\0') throw std::runtime_error("model file: not a number: " + word);
  return value;
}

Eigen::Vector3d vector3(std::istream & in) {
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = number(in);
  return v;
}

Model::JointModel joint_model(const std::string & type, const Eigen::Vector3d & axis) {
  if (type == "JointModelRX") return Joints::JointModelRX();
  if (type == "JointModelRY") return Joints::JointModelRY();
  if (type == "JointModelRZ") return Joints::JointModelRZ();
  if (type == "JointModelRevoluteUnaligned") return Joints::JointModelRevoluteUnaligned(axis);
  if (type == "JointModelPX") return Joints::JointModelPX();
  if (type == "JointModelPY") return Joints::JointModelPY();
  if (type == "JointModelPZ") return Joints::JointModelPZ();
  if (type == "JointModelPrismaticUnaligned") return Joints::JointModelPrismaticUnaligned(axis);
  throw std::invalid_argument("only revolute and prismatic joints are supported, not " + type);
}

Model read_model(const std::string & path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  Model model;
  std::string word;
  if (!(in >> word) || word != "gravity") throw std::runtime_error("model file: no gravity line");
  const Eigen::Vector3d linear = vector3(in);
  model.gravity = pinocchio::Motion(linear, vector3(in));
  while (in >> word) {
    if (word != "joint") throw std::runtime_error("model file: unexpected " + word);
    pinocchio::JointIndex parent;
    std::string type;
    in >> parent >> type;
    const Eigen::Vector3d axis = vector3(in);
    Eigen::Matrix3d rotation;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rotation(r, c) = number(in);
    const Eigen::Vector3d translation = vector3(in);
    const double armature = number(in);
    const pinocchio::SE3 placement(rotation, translation);
    const auto id = model.addJoint(parent, joint_model(type, axis), placement, "joint" + std::to_string(model.njoints));
    model.armature.segment(model.idx_vs[id], model.nvs[id]).setConstant(armature);
  }
  return model;
}

}  // namespace

int main(int argc, char ** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " MODEL.txt OUT_DIR\n";
    return 2;
  }
  try {
    const Model model = read_model(argv[1]);
    const std::string out = argv[2];
    for (auto save : {tarek_gen::save_aba, tarek_gen::save_rnea, tarek_gen::save_crba}) save(model, out);
  } catch (const std::invalid_argument & e) {
    std::cerr << "tarek-dyngen: " << e.what() << "\n";
    return 2;
  } catch (const std::exception & e) {
    std::cerr << "tarek-dyngen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
