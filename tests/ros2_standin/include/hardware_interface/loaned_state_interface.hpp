// Stand-in (tests only) for hardware_interface/loaned_state_interface.hpp of ROS 2 Jazzy.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include "hardware_interface/handle.hpp"
namespace hardware_interface
{
class LoanedStateInterface
{
public:
  using Deleter = std::function<void(void)>;
  explicit LoanedStateInterface(StateInterface::ConstSharedPtr state_interface)
  : state_interface_(std::move(state_interface))
  {
  }
  LoanedStateInterface(const LoanedStateInterface & other) = delete;
  LoanedStateInterface(LoanedStateInterface && other) = default;
  virtual ~LoanedStateInterface() = default;
  const std::string & get_name() const { return state_interface_->get_name(); }
  const std::string & get_interface_name() const { return state_interface_->get_interface_name(); }
  const std::string & get_prefix_name() const { return state_interface_->get_prefix_name(); }
  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional(unsigned int max_tries = 10) const
  {
    (void)max_tries;
    return state_interface_->get_optional<T>();
  }

private:
  StateInterface::ConstSharedPtr state_interface_;
};
}  // namespace hardware_interface
