// depthcue: a bounded queue with a stated overflow policy, used between every two
// threads of the device service and the host SDK.
//
// Policies when the queue is full:
//   kDropOldest  - the new item goes in, the oldest waiting item comes out and is
//                  handed back to the caller (and counted): "latest frame wins",
//                  for display streams and the capture -> processing hand-over.
//   kRejectNew   - the new item is refused (and counted); for queues whose items
//                  must not be lost silently (the caller reacts, e.g. closes a
//                  connection whose client does not read its control replies).
// close() wakes every waiter: pop() then drains what is left and returns false
// once the queue is empty; push() after close() is refused. close_and_clear()
// drops what is left in the same step.
//
// Thread-safety: thread-safe; any number of producers and consumers.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

namespace depthcue {

enum class OverflowPolicy { kDropOldest, kRejectNew };

template <typename T>
class BoundedQueue {
 public:
  BoundedQueue(std::size_t capacity, OverflowPolicy policy)
      : capacity_(capacity == 0 ? 1 : capacity), policy_(policy) {}

  struct PushResult {
    bool accepted = false;       ///< false: refused (kRejectNew full, or closed)
    std::optional<T> dropped;    ///< kDropOldest: the item that made room
  };

  PushResult push(T item) {
    PushResult r;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closed_) return r;
      if (items_.size() >= capacity_) {
        if (policy_ == OverflowPolicy::kRejectNew) {
          ++rejected_;
          return r;
        }
        r.dropped.emplace(std::move(items_.front()));
        items_.pop_front();
        ++dropped_;
      }
      items_.push_back(std::move(item));
      ++pushed_;
      r.accepted = true;
    }
    cv_.notify_one();
    return r;
  }

  /// Waits at most `timeout` for an item. False on timeout, or when closed and empty.
  template <typename Rep, typename Period>
  bool pop(T* out, std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; })) return false;
    if (items_.empty()) return false;
    *out = std::move(items_.front());
    items_.pop_front();
    return true;
  }

  bool try_pop(T* out) { return pop(out, std::chrono::milliseconds(0)); }

  /// Wakes every waiter; later pushes are refused.
  void close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }

  /// close() and clear() in one step: no waiter woken by the close can take an
  /// item first (a cancelled consumer gets nothing that was waiting).
  void close_and_clear() {
    std::deque<T> dropped;
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
      dropped.swap(items_);
    }
    cv_.notify_all();
  }

  /// Removes every waiting item (e.g. to release their memory early).
  void clear() {
    std::lock_guard<std::mutex> lock(mu_);
    items_.clear();
  }

  bool closed() const {
    std::lock_guard<std::mutex> lock(mu_);
    return closed_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mu_);
    return items_.size();
  }
  std::size_t capacity() const { return capacity_; }
  OverflowPolicy policy() const { return policy_; }
  std::uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }
  std::uint64_t rejected() const {
    std::lock_guard<std::mutex> lock(mu_);
    return rejected_;
  }
  std::uint64_t pushed() const {
    std::lock_guard<std::mutex> lock(mu_);
    return pushed_;
  }

  /// Calls f(const T&) for every waiting item, oldest first, under the lock.
  template <typename F>
  void for_each(F&& f) const {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& i : items_) f(i);
  }

 private:
  const std::size_t capacity_;
  const OverflowPolicy policy_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<T> items_;
  bool closed_ = false;
  std::uint64_t dropped_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t pushed_ = 0;
};

}  // namespace depthcue
