// Stand-in (tests only) for controller_interface/controller_interface.hpp of ROS 2 Jazzy.
#pragma once
#include <memory>
#include "controller_interface/controller_interface_base.hpp"
namespace controller_interface
{
class ControllerInterface : public controller_interface::ControllerInterfaceBase
{
public:
  ControllerInterface() = default;
  virtual ~ControllerInterface() = default;
  bool is_chainable() const final { return false; }
};
using ControllerInterfaceSharedPtr = std::shared_ptr<ControllerInterface>;
}  // namespace controller_interface
