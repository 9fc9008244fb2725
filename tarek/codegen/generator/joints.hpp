// The joint types tarek's arms use (1-DoF revolute and prismatic: nq = nv = 1), as a Pinocchio joint
// collection. Pinocchio's algorithms are templates over the collection and visit every joint type
// it holds: on casadi::SX, its default collection's 25 types are most of the generator's build
// time, 8 types cut that. Pinocchio copies a model from its default collection into this one
// (ModelTpl::operator=), throwing for a joint type not held here. Pinocchio asks boost::get for a
// mimic joint, which this collection does not hold: the generator compiles with
// BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT, whose get answers "none" instead of failing to compile.
#pragma once

#include <pinocchio/multibody.hpp>

#include <boost/variant.hpp>

namespace tarek_gen {

template <typename _Scalar, int _Options>
struct JointCollectionTpl {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;

  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 0> JointModelPX;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 1> JointModelPY;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 2> JointModelPZ;
  typedef pinocchio::JointModelPrismaticUnalignedTpl<Scalar, Options> JointModelPrismaticUnaligned;
  typedef pinocchio::JointModelMimicTpl<Scalar, Options, JointCollectionTpl> JointModelMimic;

  typedef boost::variant<JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned, JointModelPX,
                         JointModelPY, JointModelPZ, JointModelPrismaticUnaligned>
      JointModelVariant;

  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 0> JointDataPX;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 1> JointDataPY;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 2> JointDataPZ;
  typedef pinocchio::JointDataPrismaticUnalignedTpl<Scalar, Options> JointDataPrismaticUnaligned;
  typedef pinocchio::JointDataMimicTpl<Scalar, Options, JointCollectionTpl> JointDataMimic;

  typedef boost::variant<JointDataRX, JointDataRY, JointDataRZ, JointDataRevoluteUnaligned, JointDataPX, JointDataPY,
                         JointDataPZ, JointDataPrismaticUnaligned>
      JointDataVariant;
};

}  // namespace tarek_gen
