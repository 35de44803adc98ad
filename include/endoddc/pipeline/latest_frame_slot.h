// A one-place mailbox between a producer (the nodelet's callbacks) and one consumer (its worker):
// the newest item wins, an item not taken in time is dropped and counted, nothing queues without
// bound. ROS-free and thread-safe.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <utility>

namespace endoddc::pipeline {

template <typename T>
class LatestFrameSlot {
 public:
  /// Stores `item`; an item still waiting is replaced and counted as dropped. Returns false (and
  /// drops nothing, stores nothing) once closed.
  bool put(T item) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return false;
      if (item_) ++dropped_;
      item_ = std::move(item);
      ++put_;
    }
    ready_.notify_one();
    return true;
  }

  /// Waits until an item is there or the slot is closed; returns the item, or nullopt once closed
  /// (an item put before close() is still delivered first).
  std::optional<T> take() {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [&] { return item_.has_value() || closed_; });
    return pop_locked();
  }

  /// As take(), but gives up after `timeout` (nullopt).
  template <typename Rep, typename Period>
  std::optional<T> take_for(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait_for(lock, timeout, [&] { return item_.has_value() || closed_; });
    return pop_locked();
  }

  /// Wakes every waiter; later put() calls are refused.
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }
  /// Items replaced before anyone took them.
  uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  /// Items accepted by put().
  uint64_t put_count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return put_;
  }

 private:
  std::optional<T> pop_locked() {
    std::optional<T> out = std::move(item_);
    item_.reset();
    return out;
  }

  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::optional<T> item_;
  bool closed_ = false;
  uint64_t dropped_ = 0;
  uint64_t put_ = 0;
};

}  // namespace endoddc::pipeline
