// Options of the conditional diffusion refinement (`lrdm`, NETWORK.md §6 and §9.2) and its UNet.
// ModelOptions (model/) holds one DiffusionOptions; the diffusion layer itself names nothing above it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace endoddc::diffusion {

/// Where the DDIM sampler starts (DESIGN.md §3).
enum class DiffusionInit {
  kCoarseDepth,  ///< the paper: x_T = forward-diffused normalised backbone depth
  kNoise,        ///< the reference code: x_T ~ N(0, I)
};
/// The grid the diffusion UNet runs on (NETWORK.md §9.2).
enum class DiffusionGrid {
  kNative,    ///< 1/4 resolution, padded on the right/bottom to a multiple of 8
  kOfficial,  ///< nearest resize to a fixed grid (64x64) and back, as the reference code
};
/// What conditions the UNet.
enum class DiffusionCondition {
  kHidden,  ///< 1x1 projection of the depth-GRU hidden state (the reference)
  kNone,    ///< a zero condition map (the paper's "w/o Depth Grad" ablation)
};
/// Which timesteps the DDIM sampler visits (noise_schedule.h, ddim_timesteps).
enum class TimestepSpacing {
  kLeading,   ///< the reference: 0, R/S, 2R/S, ... reversed (950 ... 0 for R = 1000, S = 20)
  kTrailing,  ///< from the top of the range down: R-1, R-1-R/S, ... (999 ... 49), so few steps still
              ///< start at the noise level the range names
};
/// Over which elements the 2%/98% quantiles of the normalisation are taken.
enum class QuantileScope {
  kSample,  ///< per sample (identical to the reference at B = 1)
  kBatch,   ///< over the whole batch, as the reference code
};

/// Noise-prediction UNet (ermongroup DDIM style, NETWORK.md §6.4).
struct UnetOptions {
  int64_t channels = 64;
  std::vector<int64_t> channel_mult{1, 1, 2, 4};
  int64_t num_res_blocks = 2;
  int64_t attention_level = 2;  ///< the one level with attention (besides the mid block)
  int64_t groups = 32;          ///< GroupNorm groups (eps 1e-6)
  double dropout = 0.0;
};

/// Conditional DDIM refinement (`lrdm`, NETWORK.md §6).
struct DiffusionOptions {
  int64_t train_timesteps = 1000;
  double beta_start = 1e-4;
  double beta_end = 2e-2;
  int64_t sampling_steps = 20;
  double eta = 0.0;
  TimestepSpacing timestep_spacing = TimestepSpacing::kLeading;
  /// 0: the sampled range is every training timestep (the reference). t in [1, T-1]: the range is
  /// [0, t], so with init coarse_depth the coarse depth is forward-diffused to (about) t instead of
  /// the top of the schedule, where at t = 950 it weighs ~1 % against the noise.
  int64_t start_step = 0;
  DiffusionInit init = DiffusionInit::kCoarseDepth;
  DiffusionGrid grid = DiffusionGrid::kNative;
  DiffusionCondition condition = DiffusionCondition::kHidden;
  QuantileScope quantile_scope = QuantileScope::kSample;
  double quantile_low = 0.02;
  double quantile_high = 0.98;
  int64_t official_grid_height = 64;
  int64_t official_grid_width = 64;
  UnetOptions unet;

  /// The number of timesteps sampling draws from: start_step + 1, or train_timesteps when it is 0.
  int64_t sampled_range() const { return start_step > 0 ? start_step + 1 : train_timesteps; }

  /// Throws std::invalid_argument naming the first inconsistent field ("diffusion.<field> ...").
  void validate() const;
};

const char* to_string(DiffusionInit v);
const char* to_string(DiffusionGrid v);
const char* to_string(DiffusionCondition v);
const char* to_string(QuantileScope v);
const char* to_string(TimestepSpacing v);
/// Parse the lower-case names printed by to_string; throw std::invalid_argument otherwise.
DiffusionInit parse_diffusion_init(const std::string& s);
DiffusionGrid parse_diffusion_grid(const std::string& s);
DiffusionCondition parse_diffusion_condition(const std::string& s);
QuantileScope parse_quantile_scope(const std::string& s);
TimestepSpacing parse_timestep_spacing(const std::string& s);

/// The fields of UnetOptions for io/options_document.h (V = OptionsReader or OptionsWriter).
template <typename V>
void visit(V& v, UnetOptions& o) {
  v.field("channels", o.channels);
  v.field("channel_mult", o.channel_mult);
  v.field("num_res_blocks", o.num_res_blocks);
  v.field("attention_level", o.attention_level);
  v.field("groups", o.groups);
  v.field("dropout", o.dropout);
}

/// The fields of DiffusionOptions for io/options_document.h.
template <typename V>
void visit(V& v, DiffusionOptions& o) {
  v.field("train_timesteps", o.train_timesteps);
  v.field("beta_start", o.beta_start);
  v.field("beta_end", o.beta_end);
  v.field("sampling_steps", o.sampling_steps);
  v.field("eta", o.eta);
  v.enum_field("timestep_spacing", o.timestep_spacing, parse_timestep_spacing);
  v.field("start_step", o.start_step);
  v.enum_field("init", o.init, parse_diffusion_init);
  v.enum_field("grid", o.grid, parse_diffusion_grid);
  v.enum_field("condition", o.condition, parse_diffusion_condition);
  v.enum_field("quantile_scope", o.quantile_scope, parse_quantile_scope);
  v.field("quantile_low", o.quantile_low);
  v.field("quantile_high", o.quantile_high);
  v.field("official_grid_height", o.official_grid_height);
  v.field("official_grid_width", o.official_grid_width);
  visit_child(v, "unet", o.unet);
}

}  // namespace endoddc::diffusion
