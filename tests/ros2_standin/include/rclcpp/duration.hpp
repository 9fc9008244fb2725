// Stand-in (tests only) for rclcpp/duration.hpp of ROS 2 Jazzy.
#pragma once
#include <chrono>
#include <cstdint>
namespace rclcpp
{
class Duration
{
public:
  explicit Duration(std::chrono::nanoseconds nanoseconds) : ns_(nanoseconds.count()) {}
  static Duration from_seconds(double seconds)
  {
    return Duration(std::chrono::nanoseconds(static_cast<int64_t>(seconds * 1e9)));
  }
  int64_t nanoseconds() const { return ns_; }
  double seconds() const { return 1e-9 * static_cast<double>(ns_); }

private:
  int64_t ns_;
};
}  // namespace rclcpp
