// Stand-in (tests only) for rclcpp/publisher.hpp of ROS 2 Jazzy: Publisher<MessageT>::SharedPtr
// and publish(const MessageT &). A published message goes to the stand-in's sink for its type
// (standin::sink<MessageT>(), set by the test's replay; one per process: the replay is linked
// with -rdynamic, so the controller plugin's instantiation resolves to the executable's).
#pragma once
#include <functional>
#include <memory>
#include <string>
namespace rclcpp
{
namespace standin
{
template <typename MessageT>
std::function<void(const MessageT &)> & sink()
{
  static std::function<void(const MessageT &)> function;
  return function;
}
}  // namespace standin

template <typename MessageT>
class Publisher
{
public:
  using SharedPtr = std::shared_ptr<Publisher<MessageT>>;
  explicit Publisher(std::string topic) : topic_(std::move(topic)) {}
  virtual ~Publisher() = default;
  virtual void publish(const MessageT & msg)
  {
    if (standin::sink<MessageT>()) standin::sink<MessageT>()(msg);
  }
  const char * get_topic_name() const { return topic_.c_str(); }

private:
  std::string topic_;
};
}  // namespace rclcpp
