// Folders of RGB / depth image pairs (C3VD and StereoMIS-style layouts).
//
// A frame is a colour image `<prefix><color_suffix>` (8-bit RGB PNG) beside a single-channel depth
// image `<prefix><depth_suffix>` with depth_mm = value * mm_per_unit; value 0 (and, where
// max_value_invalid, the largest value of the bit depth) is invalid. Reading uses OpenCV
// imgcodecs. Intrinsics: the format's camera preset scaled to the image size (or, for StereoMIS,
// the preset of the sequence, chosen by a substring of the path).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "endoddc/data/depth_sample.h"
#include "endoddc/data/intrinsics.h"
#include "endoddc/data/sample_processing.h"

namespace endoddc::data {

struct FolderFormat {
  std::string name;
  std::string color_suffix = "_color.png";
  std::string depth_suffix = "_depth.tiff";
  double mm_per_unit = 100.0 / 65535.0;
  std::vector<int> depth_bits{16};  ///< accepted bit depths of the depth images (8, 16)
  bool max_value_invalid = true;    ///< 2^bits - 1 marks invalid depth (C3VD's 65535)
  int write_bits = 16;              ///< bit depth write_folder_frame uses
  CameraPreset camera;              ///< intrinsics preset (scaled to the image size)
  /// Presets for paths containing a substring, checked in order before `camera`.
  std::vector<std::pair<std::string, CameraPreset>> camera_by_path;

  /// C3VD: NNNN_color.png + NNNN_depth.tiff, uint16, mm = v / 65535 * 100, 0 and 65535 invalid.
  static FolderFormat c3vd();
  /// StereoMIS-style pseudo-depth: NNNN_color.png + NNNN_depth.png, 8- or 16-bit, mm = v, 0
  /// invalid; StereoMIS intrinsics ("P1" in the path selects the P1 camera).
  static FolderFormat stereomis();
  /// The camera preset for a frame at `path`.
  const CameraPreset& camera_for(const std::string& path) const;
};

/// Reads one frame (sparse depth all zero). Throws DataError naming the file for a missing,
/// undecodable (truncated) or malformed image: wrong channel count or bit depth, or sizes that
/// differ between colour and depth.
DepthSample read_folder_frame(const std::string& color_path, const std::string& depth_path,
                              const FolderFormat& format);

/// Writes `<prefix><color_suffix>` and `<prefix><depth_suffix>` (creating folders); depth is
/// quantised to round(mm / mm_per_unit), 0 where invalid; a value that rounds onto the invalid
/// top code (C3VD: 100 mm -> 65535) is stored one code lower. Throws DataError if a file cannot
/// be written or a depth lies beyond the format's range (C3VD: above 100 mm).
void write_folder_frame(const std::string& prefix, const DepthSample& sample, const FolderFormat& format);

/// Every frame under a folder (searched recursively, sorted by path): `torch::data` dataset of
/// DepthSample. Construction lists the pairs and throws DataError for a missing folder, a folder
/// without frames, or a colour image without its depth partner; get() throws DataError for an
/// unreadable file. Thread-safe reads.
class ImageFolderDataset : public torch::data::datasets::Dataset<ImageFolderDataset, DepthSample> {
 public:
  ImageFolderDataset(const std::string& root, FolderFormat format, SampleProcessing processing = {});

  DepthSample get(size_t index) override;
  torch::optional<size_t> size() const override;

  /// The colour / depth files of frame `index`.
  const std::pair<std::string, std::string>& files(size_t index) const;
  /// Mixed into the processing seed, so augmentations differ between epochs.
  void set_epoch(uint64_t epoch) { epoch_ = epoch; }

 private:
  FolderFormat format_;
  SampleProcessing processing_;
  std::vector<std::pair<std::string, std::string>> pairs_;
  uint64_t epoch_ = 0;
};

}  // namespace endoddc::data
