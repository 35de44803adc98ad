// LatestFrameSlot: newest item wins, drops are counted, close() releases the consumer.
#include "endoddc/pipeline/latest_frame_slot.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace endoddc::pipeline {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(LatestFrameSlot, NewestItemReplacesTheWaitingOne) {
  LatestFrameSlot<int> slot;
  EXPECT_TRUE(slot.put(1));
  EXPECT_TRUE(slot.put(2));
  EXPECT_EQ(slot.dropped(), 1u);
  EXPECT_EQ(slot.put_count(), 2u);
  EXPECT_EQ(slot.take(), 2);
  EXPECT_EQ(slot.take_for(1ms), std::nullopt);  // taking empties the slot
  EXPECT_EQ(slot.dropped(), 1u);
}

TEST(LatestFrameSlot, HoldsMoveOnlyItems) {
  LatestFrameSlot<std::unique_ptr<int>> slot;
  EXPECT_TRUE(slot.put(std::make_unique<int>(7)));
  const auto item = slot.take();
  ASSERT_TRUE(item.has_value());
  EXPECT_EQ(**item, 7);
}

TEST(LatestFrameSlot, FastProducerSlowConsumer) {
  constexpr int kItems = 1000;
  LatestFrameSlot<int> slot;
  std::vector<int> taken;
  std::thread consumer([&] {
    while (auto item = slot.take()) {
      taken.push_back(*item);
      std::this_thread::sleep_for(200us);
    }
  });
  for (int i = 1; i <= kItems; ++i) {
    EXPECT_TRUE(slot.put(i));
    if (i % 100 == 0) std::this_thread::sleep_for(1ms);  // let the consumer take some
  }
  slot.close();
  consumer.join();

  EXPECT_EQ(slot.put_count(), static_cast<uint64_t>(kItems));
  EXPECT_EQ(slot.dropped() + taken.size(), slot.put_count());
  ASSERT_FALSE(taken.empty());
  EXPECT_GT(slot.dropped(), 0u);  // the consumer is far slower than the producer
  for (size_t i = 1; i < taken.size(); ++i) ASSERT_LT(taken[i - 1], taken[i]) << "at " << i;
  // An item put before close() is still delivered.
  EXPECT_EQ(taken.back(), kItems);
}

TEST(LatestFrameSlot, CloseWakesABlockedTake) {
  LatestFrameSlot<int> slot;
  std::atomic<bool> returned{false};
  std::optional<int> result = 42;
  Clock::time_point returned_at;
  std::thread consumer([&] {
    result = slot.take();
    returned_at = Clock::now();
    returned = true;
  });
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(returned.load());  // still blocked: nothing was put
  const auto closed_at = Clock::now();
  slot.close();
  consumer.join();
  EXPECT_EQ(result, std::nullopt);
  EXPECT_LT(returned_at - closed_at, 500ms);
  EXPECT_TRUE(slot.closed());
}

TEST(LatestFrameSlot, PutAfterCloseIsRefused) {
  LatestFrameSlot<int> slot;
  EXPECT_TRUE(slot.put(1));
  slot.close();
  EXPECT_FALSE(slot.put(2));
  EXPECT_EQ(slot.put_count(), 1u);
  EXPECT_EQ(slot.dropped(), 0u);  // the refused item replaced nothing
  EXPECT_EQ(slot.take(), 1);      // the item from before close()
  EXPECT_EQ(slot.take(), std::nullopt);
  EXPECT_EQ(slot.take_for(1s), std::nullopt);  // closed: returns at once
}

TEST(LatestFrameSlot, TakeForTimesOut) {
  LatestFrameSlot<int> slot;
  const auto start = Clock::now();
  EXPECT_EQ(slot.take_for(30ms), std::nullopt);
  EXPECT_GE(Clock::now() - start, 30ms);
  EXPECT_FALSE(slot.closed());
}

TEST(LatestFrameSlot, TakeForReturnsAnItemPutWhileWaiting) {
  LatestFrameSlot<int> slot;
  std::thread producer([&] {
    std::this_thread::sleep_for(20ms);
    slot.put(5);
  });
  const auto start = Clock::now();
  EXPECT_EQ(slot.take_for(10s), 5);
  EXPECT_LT(Clock::now() - start, 5s);
  producer.join();
}

}  // namespace
}  // namespace endoddc::pipeline
