// Stand-in (tests only) for rclcpp_lifecycle/state.hpp of ROS 2 Jazzy (lifecycle_msgs ids).
#pragma once
#include <cstdint>
#include <string>
namespace rclcpp_lifecycle
{
class State
{
public:
  State(uint8_t id, const std::string & label) : id_(id), label_(label) {}
  virtual ~State() = default;
  uint8_t id() const { return id_; }
  std::string label() const { return label_; }

private:
  uint8_t id_;
  std::string label_;
};
}  // namespace rclcpp_lifecycle
