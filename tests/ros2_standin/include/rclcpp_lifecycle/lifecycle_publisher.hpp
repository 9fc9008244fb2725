// Stand-in (tests only) for rclcpp_lifecycle/lifecycle_publisher.hpp of ROS 2 Jazzy: what a
// LifecycleNode's create_publisher returns, an rclcpp::Publisher (activated with its node).
#pragma once
#include <memory>
#include <string>
#include "rclcpp/publisher.hpp"
namespace rclcpp_lifecycle
{
template <typename MessageT>
class LifecyclePublisher : public rclcpp::Publisher<MessageT>
{
public:
  using SharedPtr = std::shared_ptr<LifecyclePublisher<MessageT>>;
  explicit LifecyclePublisher(std::string topic) : rclcpp::Publisher<MessageT>(std::move(topic)) {}
};
}  // namespace rclcpp_lifecycle
