// The diffusion-schedule flags shared by the tools that run a CompletionPipeline (evaluate, bench,
// evaluate_bag): one spelling and one meaning everywhere (pipeline/diffusion_sampling.h).
#pragma once

#include <CLI/CLI.hpp>

#include "endoddc/pipeline/diffusion_sampling.h"

namespace endoddc::tools {

inline void add_sampling_flags(CLI::App& app, pipeline::DiffusionSampling& sampling) {
  app.add_option("--sampling", sampling.preset,
                 "diffusion schedule: model (stored with the weights; the others cost accuracy) or reference (20 leading steps)");
  app.add_option("--sampling-steps", sampling.steps, "DDIM steps (overrides the --sampling preset's)");
  app.add_option("--timestep-spacing", sampling.spacing, "leading | trailing (overrides the preset's)");
  app.add_option("--start-step", sampling.start_step,
                 "diffuse the coarse depth to this timestep and sample from there (0 = the whole schedule)");
}

}  // namespace endoddc::tools
