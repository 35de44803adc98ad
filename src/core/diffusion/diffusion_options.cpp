#include "endoddc/diffusion/diffusion_options.h"

#include <initializer_list>
#include <stdexcept>

namespace endoddc::diffusion {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

template <typename E>
E parse_enum(const std::string& s, const char* field, std::initializer_list<E> values) {
  std::string known;
  for (E v : values) {
    if (s == to_string(v)) return v;
    known += std::string(known.empty() ? "" : ", ") + to_string(v);
  }
  throw std::invalid_argument(std::string(field) + " '" + s + "' is not one of " + known);
}

}  // namespace

void DiffusionOptions::validate() const {
  require(train_timesteps >= 2, "diffusion.train_timesteps must be >= 2");
  require(sampling_steps >= 1 && sampling_steps <= train_timesteps,
          "diffusion.sampling_steps must be in [1, train_timesteps]");
  require(start_step >= 0 && start_step < train_timesteps, "diffusion.start_step must be in [0, train_timesteps - 1]");
  require(sampling_steps <= sampled_range(), "diffusion.sampling_steps must not exceed the sampled range "
                                             "(start_step + 1, or train_timesteps when start_step is 0)");
  require(timestep_spacing == TimestepSpacing::kTrailing || sampled_range() % sampling_steps == 0,
          "diffusion.sampling_steps must divide the sampled range for leading spacing (else use trailing)");
  require(start_step == 0 || init == DiffusionInit::kCoarseDepth,
          "diffusion.start_step needs init coarse_depth (pure noise belongs at the top of the schedule)");
  require(beta_start > 0 && beta_end < 1 && beta_start < beta_end,
          "diffusion betas must satisfy 0 < beta_start < beta_end < 1");
  require(eta >= 0, "diffusion.eta must be >= 0");
  require(quantile_low >= 0 && quantile_high <= 1 && quantile_low < quantile_high,
          "diffusion quantiles must satisfy 0 <= low < high <= 1");
  const auto& u = unet;
  require(!u.channel_mult.empty(), "diffusion.unet.channel_mult must not be empty");
  require(u.channels > 0 && u.num_res_blocks >= 1 && u.groups >= 1, "diffusion.unet sizes must be positive");
  for (auto m : u.channel_mult) {
    require(m >= 1 && (u.channels * m) % u.groups == 0, "diffusion.unet: every level width must be divisible by groups");
  }
  require(u.channels % u.groups == 0, "diffusion.unet.channels must be divisible by groups");
  const int64_t grid_multiple = int64_t{1} << (u.channel_mult.size() - 1);
  require(official_grid_height % grid_multiple == 0 && official_grid_width % grid_multiple == 0,
          "diffusion official grid must be a multiple of 2^(levels-1)");
  require(u.dropout >= 0 && u.dropout < 1, "diffusion.unet.dropout must be in [0, 1)");
}

const char* to_string(DiffusionInit v) { return v == DiffusionInit::kCoarseDepth ? "coarse_depth" : "noise"; }
const char* to_string(DiffusionGrid v) { return v == DiffusionGrid::kNative ? "native" : "official"; }
const char* to_string(DiffusionCondition v) { return v == DiffusionCondition::kHidden ? "hidden" : "none"; }
const char* to_string(TimestepSpacing v) { return v == TimestepSpacing::kLeading ? "leading" : "trailing"; }
const char* to_string(QuantileScope v) { return v == QuantileScope::kSample ? "sample" : "batch"; }

DiffusionInit parse_diffusion_init(const std::string& s) {
  return parse_enum(s, "diffusion.init", {DiffusionInit::kCoarseDepth, DiffusionInit::kNoise});
}
DiffusionGrid parse_diffusion_grid(const std::string& s) {
  return parse_enum(s, "diffusion.grid", {DiffusionGrid::kNative, DiffusionGrid::kOfficial});
}
DiffusionCondition parse_diffusion_condition(const std::string& s) {
  return parse_enum(s, "diffusion.condition", {DiffusionCondition::kHidden, DiffusionCondition::kNone});
}
TimestepSpacing parse_timestep_spacing(const std::string& s) {
  return parse_enum(s, "diffusion.timestep_spacing", {TimestepSpacing::kLeading, TimestepSpacing::kTrailing});
}
QuantileScope parse_quantile_scope(const std::string& s) {
  return parse_enum(s, "quantile_scope", {QuantileScope::kSample, QuantileScope::kBatch});
}

}  // namespace endoddc::diffusion
