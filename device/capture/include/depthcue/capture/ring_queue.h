// depthcue: a double-ended queue of fixed capacity over one allocation, for the
// per-frame bookkeeping of the capture backends (std::deque allocates and frees
// blocks as it goes, and nothing in the frame path may allocate per frame).
//
// Thread-safety: value type, not thread-safe.
#pragma once

#include <cassert>
#include <cstddef>
#include <vector>

namespace depthcue::capture {

template <typename T>
class RingQueue {
 public:
  explicit RingQueue(std::size_t capacity = 1) : slots_(capacity > 0 ? capacity : 1) {}
  std::size_t capacity() const { return slots_.size(); }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == slots_.size(); }
  /// The caller keeps size() below capacity() (asserted).
  void push_back(const T& v) {
    assert(!full());
    slots_[(head_ + size_) % slots_.size()] = v;
    ++size_;
  }
  void pop_front() {
    assert(!empty());
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  void pop_back() {
    assert(!empty());
    --size_;
  }
  T& front() { return slots_[head_]; }
  const T& front() const { return slots_[head_]; }
  T& back() { return slots_[(head_ + size_ - 1) % slots_.size()]; }
  const T& back() const { return slots_[(head_ + size_ - 1) % slots_.size()]; }
  void clear() {
    head_ = 0;
    size_ = 0;
  }

 private:
  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace depthcue::capture
