// The learning-rate schedule with the figures of NETWORK.md §11.5.
#include <gtest/gtest.h>

#include <stdexcept>

#include "endoddc/train/lr_schedule.h"

namespace endoddc::train {
namespace {

constexpr double kLr0 = 5e-4;
constexpr int64_t kIters = 100;

double lr(int64_t epoch, int64_t iteration, int64_t iters = kIters) {
  return learning_rate(ScheduleOptions{}, kLr0, epoch, iteration, iters);
}

TEST(LrSchedule, WarmUpInEpochOneIsLr0TimesNOverItersPlusOne) {
  EXPECT_DOUBLE_EQ(lr(1, 1), kLr0 * 1.0 / 101.0);
  EXPECT_DOUBLE_EQ(lr(1, 2), kLr0 * 2.0 / 101.0);
  EXPECT_DOUBLE_EQ(lr(1, 50), kLr0 * 50.0 / 101.0);
  EXPECT_DOUBLE_EQ(lr(1, 100), kLr0 * 100.0 / 101.0);
  // Strictly increasing and below lr0 throughout.
  for (int64_t n = 2; n <= kIters; ++n) {
    EXPECT_GT(lr(1, n), lr(1, n - 1));
    EXPECT_LT(lr(1, n), kLr0);
  }
  // The reference computes lr0 * n / max in this order; the values are equal bit for bit.
  EXPECT_EQ(lr(1, 37), kLr0 * 37.0 / 101.0);
}

TEST(LrSchedule, MultiStepFiguresOfTheReference) {
  // Epochs 1–18 at lr0 (after the warm-up), 19–24 at lr0/2, 25–28 at lr0/4, 29–32 at lr0/8,
  // 33–36 at lr0/16.
  for (int64_t e = 2; e <= 18; ++e) EXPECT_EQ(lr(e, 1), 5e-4) << e;
  for (int64_t e = 19; e <= 24; ++e) EXPECT_EQ(lr(e, 1), 2.5e-4) << e;
  for (int64_t e = 25; e <= 28; ++e) EXPECT_EQ(lr(e, 1), 1.25e-4) << e;
  for (int64_t e = 29; e <= 32; ++e) EXPECT_EQ(lr(e, 1), 6.25e-5) << e;
  for (int64_t e = 33; e <= 36; ++e) EXPECT_EQ(lr(e, 1), 3.125e-5) << e;
  // After the last milestone (a longer run): lr0/32.
  EXPECT_EQ(lr(37, 1), 1.5625e-5);
  // The rate is constant within an epoch after warm-up.
  EXPECT_EQ(lr(19, 1), lr(19, kIters));
}

TEST(LrSchedule, OptionsOverloadAndOtherSettings) {
  TrainOptions options;
  options.optimizer.lr = 1e-3;
  EXPECT_EQ(learning_rate(options, 19, 3, 10), 5e-4);

  ScheduleOptions no_warmup;
  no_warmup.warmup_epochs = 0;
  EXPECT_EQ(learning_rate(no_warmup, kLr0, 1, 1, kIters), kLr0);

  // Two warm-up epochs count iterations across both: n / (2 * iters + 1).
  ScheduleOptions two;
  two.warmup_epochs = 2;
  EXPECT_DOUBLE_EQ(learning_rate(two, kLr0, 2, 10, kIters), kLr0 * 110.0 / 201.0);
  EXPECT_EQ(learning_rate(two, kLr0, 3, 1, kIters), kLr0);

  ScheduleOptions quarter;
  quarter.milestones = {1, 2};
  quarter.gamma = 0.25;
  quarter.warmup_epochs = 0;
  EXPECT_EQ(learning_rate(quarter, 1.0, 1, 1, 5), 1.0);
  EXPECT_EQ(learning_rate(quarter, 1.0, 2, 1, 5), 0.25);
  EXPECT_EQ(learning_rate(quarter, 1.0, 3, 5, 5), 0.0625);
}

TEST(LrSchedule, InvalidPositionsThrow) {
  EXPECT_THROW(lr(0, 1), std::invalid_argument);
  EXPECT_THROW(lr(1, 0), std::invalid_argument);
  EXPECT_THROW(lr(1, kIters + 1), std::invalid_argument);
  EXPECT_THROW(lr(1, 1, 0), std::invalid_argument);
}

}  // namespace
}  // namespace endoddc::train
