#include "endoddc/train/lr_schedule.h"

#include <stdexcept>
#include <string>

namespace endoddc::train {

double learning_rate(const ScheduleOptions& schedule, double lr0, int64_t epoch, int64_t iteration,
                     int64_t iters_per_epoch) {
  if (epoch < 1) throw std::invalid_argument("learning_rate: epoch must be >= 1, got " + std::to_string(epoch));
  if (iters_per_epoch < 1)
    throw std::invalid_argument("learning_rate: iters_per_epoch must be >= 1, got " + std::to_string(iters_per_epoch));
  if (iteration < 1 || iteration > iters_per_epoch)
    throw std::invalid_argument("learning_rate: iteration must be in [1, " + std::to_string(iters_per_epoch) +
                                "], got " + std::to_string(iteration));

  // Repeated multiplication, as torch's MultiStepLR does, so the rates equal the reference's bit
  // for bit (0.5^m is exact anyway; other gammas would round differently with pow).
  double lr = lr0;
  for (const int64_t milestone : schedule.milestones)
    if (milestone < epoch) lr *= schedule.gamma;

  if (schedule.warmup_epochs > 0 && epoch <= schedule.warmup_epochs) {
    const int64_t n = (epoch - 1) * iters_per_epoch + iteration;
    const int64_t warmup_max = schedule.warmup_epochs * iters_per_epoch + 1;
    lr = lr * static_cast<double>(n) / static_cast<double>(warmup_max);
  }
  return lr;
}

double learning_rate(const TrainOptions& options, int64_t epoch, int64_t iteration, int64_t iters_per_epoch) {
  return learning_rate(options.schedule, options.optimizer.lr, epoch, iteration, iters_per_epoch);
}

}  // namespace endoddc::train
