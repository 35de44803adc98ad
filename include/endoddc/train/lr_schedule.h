// The learning rate of every optimizer step (NETWORK.md §11.5): linear warm-up, then MultiStep.
//
// A pure function of the position in the run, so a resumed run needs no scheduler state: the
// checkpoint's epoch and step within the epoch give the rate back.
#pragma once

#include <cstdint>

#include "endoddc/train/train_options.h"

namespace endoddc::train {

/// The rate for the optimizer step at 1-based `iteration` (1..iters_per_epoch) of 1-based `epoch`.
///
/// MultiStep: lr0 · gamma^m, m = the number of milestones < epoch (the reference steps its
/// MultiStepLR once at the end of every epoch, so milestone 18 first lowers epoch 19).
/// Warm-up (epochs 1..W, W = warmup_epochs > 0): with n = (epoch − 1) · iters_per_epoch + iteration,
/// the MultiStep rate times n / (W · iters_per_epoch + 1); for W = 1 that is the reference's
/// lr0 · n / (iters_per_epoch + 1) in epoch 1.
///
/// With the defaults and lr0 = 5e-4: epochs 1–18 at 5e-4 (after warm-up), 19–24 at 2.5e-4,
/// 25–28 at 1.25e-4, 29–32 at 6.25e-5, 33–36 at 3.125e-5.
/// Throws std::invalid_argument when epoch < 1, iters_per_epoch < 1 or iteration is outside
/// [1, iters_per_epoch].
double learning_rate(const ScheduleOptions& schedule, double lr0, int64_t epoch, int64_t iteration,
                     int64_t iters_per_epoch);

/// The same with lr0 = options.optimizer.lr and options.schedule.
double learning_rate(const TrainOptions& options, int64_t epoch, int64_t iteration, int64_t iters_per_epoch);

}  // namespace endoddc::train
