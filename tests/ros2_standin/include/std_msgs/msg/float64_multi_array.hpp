// Stand-in (tests only) for std_msgs/msg/float64_multi_array.hpp (generated from
// std_msgs/msg/Float64MultiArray.msg: MultiArrayLayout layout, float64[] data).
#pragma once
#include <cstdint>
#include <string>
#include <vector>
namespace std_msgs
{
namespace msg
{
struct MultiArrayDimension
{
  std::string label;
  uint32_t size = 0;
  uint32_t stride = 0;
};
struct MultiArrayLayout
{
  std::vector<MultiArrayDimension> dim;
  uint32_t data_offset = 0;
};
struct Float64MultiArray
{
  MultiArrayLayout layout;
  std::vector<double> data;
};
}  // namespace msg
}  // namespace std_msgs
