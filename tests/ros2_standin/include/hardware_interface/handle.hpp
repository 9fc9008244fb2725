// Stand-in (tests only) for hardware_interface/handle.hpp of ROS 2 Jazzy: a handle on a double
// owned by the hardware, named <prefix>/<interface>.
#pragma once
#include <memory>
#include <optional>
#include <string>
namespace hardware_interface
{
class Handle
{
public:
  Handle(const std::string & prefix_name, const std::string & interface_name, double * value_ptr)
  : prefix_name_(prefix_name), interface_name_(interface_name),
    handle_name_(prefix_name + "/" + interface_name), value_ptr_(value_ptr)
  {
  }
  virtual ~Handle() = default;
  const std::string & get_name() const { return handle_name_; }
  const std::string & get_interface_name() const { return interface_name_; }
  const std::string & get_prefix_name() const { return prefix_name_; }
  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional() const
  {
    return value_ptr_ ? std::optional<T>(*value_ptr_) : std::nullopt;
  }
  template <typename T>
  [[nodiscard]] bool set_value(const T & value)
  {
    if (!value_ptr_) return false;
    *value_ptr_ = value;
    return true;
  }

private:
  std::string prefix_name_, interface_name_, handle_name_;
  double * value_ptr_;
};
class StateInterface : public Handle
{
public:
  using Handle::Handle;
  using SharedPtr = std::shared_ptr<StateInterface>;
  using ConstSharedPtr = std::shared_ptr<const StateInterface>;
};
class CommandInterface : public Handle
{
public:
  using Handle::Handle;
  using SharedPtr = std::shared_ptr<CommandInterface>;
  /// Jazzy limits the command here (joint limits); the stand-in has none
  template <typename T>
  [[nodiscard]] bool set_limited_value(const T & value) { return set_value(value); }
};
}  // namespace hardware_interface
