// Stand-in (tests only) for hardware_interface/loaned_command_interface.hpp of ROS 2 Jazzy.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include "hardware_interface/handle.hpp"
namespace hardware_interface
{
class LoanedCommandInterface
{
public:
  using Deleter = std::function<void(void)>;
  explicit LoanedCommandInterface(CommandInterface::SharedPtr command_interface, Deleter && deleter)
  : command_interface_(std::move(command_interface)), deleter_(std::move(deleter))
  {
  }
  LoanedCommandInterface(const LoanedCommandInterface & other) = delete;
  LoanedCommandInterface(LoanedCommandInterface && other) = default;
  virtual ~LoanedCommandInterface()
  {
    if (deleter_) deleter_();
  }
  const std::string & get_name() const { return command_interface_->get_name(); }
  const std::string & get_interface_name() const { return command_interface_->get_interface_name(); }
  const std::string & get_prefix_name() const { return command_interface_->get_prefix_name(); }
  template <typename T>
  [[nodiscard]] bool set_value(const T & value, unsigned int max_tries = 10)
  {
    (void)max_tries;
    return command_interface_->set_limited_value(value);
  }
  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional(unsigned int max_tries = 10) const
  {
    (void)max_tries;
    return command_interface_->get_optional<T>();
  }

private:
  CommandInterface::SharedPtr command_interface_;
  Deleter deleter_;
};
}  // namespace hardware_interface
