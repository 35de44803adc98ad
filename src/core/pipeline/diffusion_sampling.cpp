#include "endoddc/pipeline/diffusion_sampling.h"

#include <stdexcept>

#include "endoddc/diffusion/noise_schedule.h"

namespace endoddc::pipeline {

void DiffusionSampling::validate() const {
  auto fail = [](const std::string& what) { throw io::ConfigError("sampling." + what); };
  if (preset != "model" && preset != "reference") fail("preset '" + preset + "' is not one of model, reference");
  if (steps < 0) fail("steps must be >= 1 (0 keeps the preset's)");
  if (!spacing.empty()) {
    try {
      diffusion::parse_timestep_spacing(spacing);
    } catch (const std::invalid_argument& e) {
      fail(std::string("spacing: ") + e.what());
    }
  }
  if (start_step < -1) fail("start_step must be >= 0 (-1 keeps the preset's)");
}

diffusion::DiffusionOptions resolve_sampling(const diffusion::DiffusionOptions& model_diffusion,
                                             const DiffusionSampling& sampling) {
  sampling.validate();
  auto out = model_diffusion;
  if (sampling.preset == "reference") {
    const diffusion::DiffusionOptions reference;
    out.sampling_steps = reference.sampling_steps;
    out.timestep_spacing = reference.timestep_spacing;
    out.start_step = reference.start_step;
  }
  if (sampling.steps > 0) out.sampling_steps = sampling.steps;
  if (!sampling.spacing.empty()) out.timestep_spacing = diffusion::parse_timestep_spacing(sampling.spacing);
  if (sampling.start_step >= 0) out.start_step = sampling.start_step;
  return out;
}

bool same_schedule(const diffusion::DiffusionOptions& a, const diffusion::DiffusionOptions& b) {
  return diffusion::ddim_timesteps(a) == diffusion::ddim_timesteps(b);
}

void check_sampling(const diffusion::DiffusionOptions& model_diffusion, const DiffusionSampling& sampling) {
  try {
    resolve_sampling(model_diffusion, sampling).validate();
  } catch (const std::invalid_argument& e) {
    throw io::ConfigError(std::string("sampling: ") + e.what());
  }
}

void apply_sampling(model::EndoDdc& model, const diffusion::DiffusionOptions& model_diffusion,
                    const DiffusionSampling& sampling) {
  const auto resolved = resolve_sampling(model_diffusion, sampling);
  try {
    model->set_diffusion_sampling(resolved.sampling_steps, resolved.timestep_spacing, resolved.start_step);
  } catch (const std::invalid_argument& e) {
    throw io::ConfigError(std::string("sampling: ") + e.what());
  }
}

std::string describe_sampling(const model::ModelOptions& options) {
  if (!options.use_diffusion) return "no diffusion";
  const auto& d = options.diffusion;
  return std::to_string(d.sampling_steps) + " DDIM steps, " + diffusion::to_string(d.timestep_spacing) +
         " spacing, " + (d.start_step > 0 ? "from t = " + std::to_string(d.start_step) : std::string("whole schedule"));
}

}  // namespace endoddc::pipeline
