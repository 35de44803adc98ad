// The renderer's output, byte for byte, over the settings that exercise every branch of it: the
// default scene, randomized scenes (several light guides with cones, blur, sensor noise,
// non-integer vignetting) and every held-out setting (an off-axis light, auto exposure, granular
// tissue, a collapsed wall). The fingerprints were recorded from the renderer before it was split
// into its stages; a change to any pixel of any of these frames fails here, so a refactoring
// that is meant to keep the renders must keep them, and a change that is meant to alter them
// records new fingerprints deliberately (the test prints them).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "endoddc/synthetic/scene_randomization.h"
#include "endoddc/synthetic/synthetic_colon.h"

namespace endoddc::synthetic {
namespace {

// FNV-1a over the bytes of the colour image and of the depth map.
uint64_t fingerprint(const RenderedFrame& frame) {
  uint64_t h = 1469598103934665603ull;
  auto add = [&h](const void* data, size_t bytes) {
    const auto* p = static_cast<const uint8_t*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  add(frame.rgb.data(), frame.rgb.size());
  add(frame.depth_mm.data(), frame.depth_mm.size() * sizeof(float));
  return h;
}

struct Case {
  std::string name;
  SceneSettings settings;
  uint64_t expected;
};

std::vector<Case> cases() {
  SceneSettings base;
  base.scene.length_mm = 320.0;
  base.render.height = 64;
  base.render.width = 80;
  std::vector<Case> out;
  out.push_back({"default", base, 0});
  for (uint64_t seed : {5u, 6u, 7u}) {
    out.push_back({"randomized_" + std::to_string(seed), draw_settings(training_randomization(), base, seed), 0});
  }
  for (const auto setting : held_out_settings()) out.push_back({held_out_name(setting), held_out(setting, base), 0});
  return out;
}

TEST(RenderFingerprint, EveryBranchRendersTheRecordedBytes) {
  const std::vector<uint64_t> recorded = {
      0xbd8832b95101a502ull,  // default
      0x84789842c6c7c1dcull,  // randomized_5
      0x6856475be833b5dfull,  // randomized_6
      0x7d359a51978c3a4dull,  // randomized_7
      0x9726a3d6f0140978ull,  // light_placement
      0xc94c2895b6a0fec9ull,  // exposure_mode
      0x963d2b6984ce728dull,  // tissue
      0x677a96cfaf08116bull,  // wall_shape
      0x888b6ed350c37b94ull,  // all
  };
  auto all = cases();
  std::string printed;
  for (size_t i = 0; i < all.size(); ++i) {
    const auto& c = all[i];
    const SyntheticColon colon(c.settings.scene, 21);
    CameraPathOptions path;
    uint64_t h = 0;
    for (int64_t frame : {0, 7}) h = h * 31 + fingerprint(colon.render(colon.path_pose(path, frame), c.settings.render, 99 + frame));
    char line[96];
    std::snprintf(line, sizeof(line), "      0x%016llxull,  // %s\n", static_cast<unsigned long long>(h), c.name.c_str());
    printed += line;
    if (i < recorded.size()) EXPECT_EQ(h, recorded[i]) << c.name;
  }
  EXPECT_EQ(recorded.size(), all.size()) << "fingerprints now:\n" << printed;
}

}  // namespace
}  // namespace endoddc::synthetic
