// Stand-in (tests only) for rclcpp_lifecycle/lifecycle_node.hpp of ROS 2 Jazzy: parameters of
// type bool, double and double[] (declare_parameter, has_parameter, get_parameter), get_logger
// and create_publisher.
#pragma once
#include <map>
#include <stdexcept>
#include <string>
#include <vector>
#include "rclcpp/logging.hpp"
#include "rclcpp/qos.hpp"
#include "rclcpp_lifecycle/lifecycle_publisher.hpp"
namespace rclcpp
{
class Parameter
{
public:
  Parameter() = default;
  explicit Parameter(bool value) : boolean_(value), is_bool_(true) {}
  explicit Parameter(double value) : scalar_(value), is_array_(false) {}
  explicit Parameter(std::vector<double> value) : array_(std::move(value)), is_array_(true) {}
  bool as_bool() const
  {
    if (!is_bool_) throw std::runtime_error("parameter is not a bool");
    return boolean_;
  }
  double as_double() const
  {
    if (is_array_ || is_bool_) throw std::runtime_error("parameter is not a double");
    return scalar_;
  }
  std::vector<double> as_double_array() const
  {
    if (!is_array_) throw std::runtime_error("parameter is not a double array");
    return array_;
  }
  template <typename T>
  T get_value() const;

private:
  bool boolean_ = false, is_bool_ = false;
  double scalar_ = 0.0;
  std::vector<double> array_;
  bool is_array_ = false;
};
template <>
inline bool Parameter::get_value<bool>() const { return as_bool(); }
template <>
inline double Parameter::get_value<double>() const { return as_double(); }
template <>
inline std::vector<double> Parameter::get_value<std::vector<double>>() const
{
  return as_double_array();
}
}  // namespace rclcpp

namespace rclcpp_lifecycle
{
class LifecycleNode
{
public:
  explicit LifecycleNode(const std::string & name) : logger_(name), name_(name) {}
  rclcpp::Logger get_logger() const { return logger_; }
  bool has_parameter(const std::string & name) const { return parameters_.count(name) != 0; }
  template <typename ParameterT>
  ParameterT declare_parameter(const std::string & name, const ParameterT & default_value)
  {
    auto override_ = overrides_.find(name);
    parameters_[name] =
      override_ != overrides_.end() ? override_->second : rclcpp::Parameter(default_value);
    return parameters_[name].get_value<ParameterT>();
  }
  rclcpp::Parameter get_parameter(const std::string & name) const { return parameters_.at(name); }
  template <typename MessageT>
  std::shared_ptr<LifecyclePublisher<MessageT>> create_publisher(
    const std::string & topic_name, const rclcpp::QoS &)
  {
    // a private name ("~/status") under the node's, as rclcpp expands it
    const std::string topic =
      topic_name.rfind("~/", 0) == 0 ? "/" + name_ + topic_name.substr(1) : topic_name;
    return std::make_shared<LifecyclePublisher<MessageT>>(topic);
  }
  /// the stand-in's parameter overrides (a real node takes them from the YAML)
  void set_override(const std::string & name, const rclcpp::Parameter & value)
  {
    overrides_[name] = value;
  }

private:
  rclcpp::Logger logger_;
  std::string name_;
  std::map<std::string, rclcpp::Parameter> parameters_, overrides_;
};
}  // namespace rclcpp_lifecycle
