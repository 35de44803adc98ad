// The diffusion's DDIM schedule at inference: the one stored with the weights, or another one for
// measuring (the evaluator's and the bench's flags, the nodelet's dynamic_reconfigure).
//
// The schedule is part of the trained model, not a free knob: the depth loss reaches the UNet
// through the sampler, so a network learns the schedule it was trained with. The shipped model,
// fine-tuned for 2 trailing steps, loses accuracy under any other schedule, and so did its 4-step
// predecessor (README, "The diffusion schedule"). For fewer steps, fine-tune for them.
#pragma once

#include <cstdint>
#include <string>

#include "endoddc/io/config_error.h"
#include "endoddc/model/endoddc.h"

namespace endoddc::pipeline {

/// A named schedule, then per-field overrides on top of it.
///   preset "model":     the schedule stored with the weights (the default);
///   preset "reference": the authors' 20 leading steps over the whole schedule.
/// steps 0, spacing "" and start_step -1 keep the preset's value.
struct DiffusionSampling {
  std::string preset = "model";
  int64_t steps = 0;          ///< DDIM steps, >= 1 (0 = the preset's)
  std::string spacing;        ///< leading | trailing ("" = the preset's)
  int64_t start_step = -1;    ///< 0 = the whole schedule, t >= 1 = start at t (-1 = the preset's)

  /// Throws io::ConfigError naming the field ("sampling.<field> ...") for a value no model accepts.
  void validate() const;

  bool operator==(const DiffusionSampling& o) const {
    return preset == o.preset && steps == o.steps && spacing == o.spacing && start_step == o.start_step;
  }
  bool operator!=(const DiffusionSampling& o) const { return !(*this == o); }
};

template <typename V>
void visit(V& v, DiffusionSampling& o) {
  v.field("preset", o.preset);
  v.field("steps", o.steps);
  v.field("spacing", o.spacing);
  v.field("start_step", o.start_step);
}

/// Whether two diffusion options visit the same timesteps (a schedule other than the trained one
/// costs accuracy).
bool same_schedule(const diffusion::DiffusionOptions& a, const diffusion::DiffusionOptions& b);

/// The model's diffusion options with `sampling` applied (not yet checked against the model).
diffusion::DiffusionOptions resolve_sampling(const diffusion::DiffusionOptions& model_diffusion,
                                             const DiffusionSampling& sampling);

/// Throws io::ConfigError when the model (whose stored schedule is `model_diffusion`) would reject
/// `sampling`; touches no model, so it may run beside one that is completing a frame.
void check_sampling(const diffusion::DiffusionOptions& model_diffusion, const DiffusionSampling& sampling);

/// Switches `model` to the resolved schedule. Throws io::ConfigError (the model unchanged) when the
/// model rejects it (e.g. a start step with noise initialisation).
void apply_sampling(model::EndoDdc& model, const diffusion::DiffusionOptions& model_diffusion,
                    const DiffusionSampling& sampling);

/// e.g. "4 DDIM steps, leading spacing, whole schedule", "2 DDIM steps, trailing spacing, from
/// t = 499", or "no diffusion" for a model without it.
std::string describe_sampling(const model::ModelOptions& options);

}  // namespace endoddc::pipeline
