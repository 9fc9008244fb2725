// Stand-in (tests only) for realtime_tools/realtime_publisher.hpp of ros-controls/realtime_tools
// (branch jazzy, 3.x): RealtimePublisher<MessageT>(publisher), the public msg_, trylock(),
// unlockAndPublish(), lock(), unlock(). The real class publishes from its own thread: trylock()
// succeeds when that thread is waiting (its turn is REALTIME) and the mutex is free;
// unlockAndPublish() hands msg_ over (turn NON_REALTIME), and the thread copies and publishes
// it, then waits again. Here the test's replay plays that thread between two updates, outside
// the allocation count: standin::publish_pending() copies and publishes every handed-over msg_.
#pragma once
#include <functional>
#include <memory>
#include <mutex>
#include <vector>
#include "rclcpp/publisher.hpp"
namespace realtime_tools
{
namespace standin
{
inline std::vector<std::function<void()>> & pending_publishers()
{
  static std::vector<std::function<void()>> publishers;
  return publishers;
}
/// the publishing thread's work: every handed-over message published (the replay calls it)
inline void publish_pending()
{
  for (auto & publish : pending_publishers()) publish();
}
}  // namespace standin

template <class MessageT>
class RealtimePublisher
{
public:
  using PublisherType = rclcpp::Publisher<MessageT>;
  using PublisherSharedPtr = typename rclcpp::Publisher<MessageT>::SharedPtr;

  MessageT msg_;

  explicit RealtimePublisher(PublisherSharedPtr publisher) : publisher_(publisher)
  {
    standin::pending_publishers().push_back([this] { publishing_step(); });
    slot_ = standin::pending_publishers().size() - 1;
  }
  ~RealtimePublisher() { standin::pending_publishers()[slot_] = [] {}; }
  RealtimePublisher(const RealtimePublisher &) = delete;
  RealtimePublisher & operator=(const RealtimePublisher &) = delete;

  bool trylock() { return !non_realtime_turn_ && msg_mutex_.try_lock(); }
  void unlockAndPublish()
  {
    non_realtime_turn_ = true;
    unlock();
  }
  void lock() { msg_mutex_.lock(); }
  void unlock() { msg_mutex_.unlock(); }

private:
  void publishing_step()
  {
    if (!non_realtime_turn_) return;
    MessageT outgoing;
    {
      std::unique_lock<std::mutex> lock(msg_mutex_);
      outgoing = msg_;
    }
    publisher_->publish(outgoing);
    non_realtime_turn_ = false;
  }

  PublisherSharedPtr publisher_;
  std::mutex msg_mutex_;
  bool non_realtime_turn_ = false;
  std::size_t slot_ = 0;
};
}  // namespace realtime_tools
