// Stand-in (tests only) for rclcpp/qos.hpp of ROS 2 Jazzy: the QoS a publisher is made with.
#pragma once
#include <cstddef>
namespace rclcpp
{
class QoS
{
public:
  explicit QoS(std::size_t history_depth) : depth_(history_depth) {}
  std::size_t depth() const { return depth_; }

private:
  std::size_t depth_;
};
class SystemDefaultsQoS : public QoS
{
public:
  SystemDefaultsQoS() : QoS(10) {}
};
}  // namespace rclcpp
