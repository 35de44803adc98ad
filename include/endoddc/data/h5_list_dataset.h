// The reference's HDF5 list format (NETWORK.md §12.1).
//
// A JSON split file {"train": [{"filename": <path relative to the data folder>}, ...], "val": [...],
// "test": [...]} lists HDF5 files, each holding `rgb` (uint8, 3 x H x W) and `depth` (float, mm,
// H x W or 1 x H x W, 0 = invalid). Files written by endoddc also hold `intrinsics` (float64
// [fx, fy, cx, cy] at H x W); without it the camera preset scaled to the image size is used.
// HDF5 is not thread-safe here, so every HDF5 call of this module is serialised by one mutex.
#pragma once

#include <map>
#include <utility>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/intrinsics.h"
#include "endoddc/data/sample_processing.h"

namespace endoddc::data {

/// Reads one file (sparse depth all zero; non-finite or negative depth becomes 0). Throws
/// DataError naming the file for a missing, truncated or non-HDF5 file, a missing dataset, or a
/// wrong dtype, rank or size.
DepthSample read_h5_frame(const std::string& path, const CameraPreset& camera = c3vd_camera());

/// Writes rgb (rounded to uint8), depth (float32 H x W) and intrinsics; throws DataError on failure.
void write_h5_frame(const std::string& path, const DepthSample& sample);

/// Writes each tensor (CPU; uint8, int64, float32 or float64; any shape) as a dataset of that
/// name and type, replacing the file. For files other tools read, and for crafting test files.
void write_h5_tensors(const std::string& path, const std::vector<std::pair<std::string, torch::Tensor>>& datasets);

/// Writes a split file; filenames are relative to the data folder.
void write_split_json(const std::string& path, const std::map<std::string, std::vector<std::string>>& splits);

/// Reads the list of one split; throws DataError naming the file for a missing or unparsable
/// file, a missing split key or a malformed entry.
std::vector<std::string> read_split_json(const std::string& path, const std::string& split);

class H5ListDataset : public torch::data::datasets::Dataset<H5ListDataset, DepthSample> {
 public:
  /// data_dir empty = the split file's folder. The files themselves are read (and checked) in get().
  H5ListDataset(const std::string& split_json, const std::string& split, std::string data_dir = "",
                SampleProcessing processing = {}, CameraPreset camera = c3vd_camera());

  DepthSample get(size_t index) override;
  torch::optional<size_t> size() const override;

  const std::string& file(size_t index) const;
  void set_epoch(uint64_t epoch) { epoch_ = epoch; }

 private:
  std::vector<std::string> files_;
  SampleProcessing processing_;
  CameraPreset camera_;
  uint64_t epoch_ = 0;
};

}  // namespace endoddc::data
