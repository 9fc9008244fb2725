// Stand-in (tests only) for rclcpp/time.hpp of ROS 2 Jazzy: the part the adapter uses.
#pragma once
#include <cstdint>
namespace rclcpp
{
class Time
{
public:
  explicit Time(int64_t nanoseconds = 0) : ns_(nanoseconds) {}
  int64_t nanoseconds() const { return ns_; }
  double seconds() const { return 1e-9 * static_cast<double>(ns_); }

private:
  int64_t ns_;
};
}  // namespace rclcpp
