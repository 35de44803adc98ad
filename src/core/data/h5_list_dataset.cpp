#include "endoddc/data/h5_list_dataset.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <system_error>

#include <H5Cpp.h>
#include <nlohmann/json.hpp>

#include "endoddc/data/data_error.h"
#include "image_codec.h"

namespace fs = std::filesystem;

namespace endoddc::data {
namespace {

// The HDF5 library in use is built without thread safety.
std::mutex& h5_mutex() {
  static std::mutex m;
  return m;
}

std::string dims_text(const std::vector<hsize_t>& dims) {
  std::string s;
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? "x" : "") + std::to_string(dims[i]);
  return s.empty() ? "a scalar" : s;
}

std::vector<hsize_t> dims_of(const H5::DataSet& ds) {
  const H5::DataSpace space = ds.getSpace();
  std::vector<hsize_t> dims(static_cast<size_t>(space.getSimpleExtentNdims()));
  if (!dims.empty()) space.getSimpleExtentDims(dims.data());
  return dims;
}

// H5Lexists rather than H5Location::nameExists, which older HDF5 releases (1.10.4) lack.
bool has_link(const H5::H5File& file, const char* name) { return H5Lexists(file.getId(), name, H5P_DEFAULT) > 0; }

H5::DataSet open_dataset(const H5::H5File& file, const std::string& path, const char* name) {
  if (!has_link(file, name)) throw DataError(path, std::string("no dataset '") + name + "'");
  return file.openDataSet(name);
}

}  // namespace

DepthSample read_h5_frame(const std::string& path, const CameraPreset& camera) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw DataError(path, "file not found");
  std::lock_guard<std::mutex> lock(h5_mutex());
  H5::Exception::dontPrint();
  try {
    if (!H5::H5File::isHdf5(path)) throw DataError(path, "not an HDF5 file");
    const H5::H5File file(path, H5F_ACC_RDONLY);

    const H5::DataSet rgb_ds = open_dataset(file, path, "rgb");
    const auto rgb_dims = dims_of(rgb_ds);
    if (rgb_ds.getTypeClass() != H5T_INTEGER || rgb_ds.getDataType().getSize() != 1) {
      throw DataError(path, "dataset 'rgb' must be uint8");
    }
    if (rgb_dims.size() != 3 || rgb_dims[0] != 3 || rgb_dims[1] == 0 || rgb_dims[2] == 0) {
      throw DataError(path, "dataset 'rgb' must be 3xHxW, is " + dims_text(rgb_dims));
    }
    const auto h = static_cast<int64_t>(rgb_dims[1]), w = static_cast<int64_t>(rgb_dims[2]);

    const H5::DataSet depth_ds = open_dataset(file, path, "depth");
    const auto depth_dims = dims_of(depth_ds);
    if (depth_ds.getTypeClass() != H5T_FLOAT) throw DataError(path, "dataset 'depth' must be floating point");
    const bool hw = depth_dims.size() == 2 && depth_dims[0] == rgb_dims[1] && depth_dims[1] == rgb_dims[2];
    const bool chw = depth_dims.size() == 3 && depth_dims[0] == 1 && depth_dims[1] == rgb_dims[1] &&
                     depth_dims[2] == rgb_dims[2];
    if (!hw && !chw) {
      throw DataError(path, "dataset 'depth' must be " + dims_text({rgb_dims[1], rgb_dims[2]}) +
                                " like 'rgb', is " + dims_text(depth_dims));
    }

    auto rgb_u8 = torch::empty({3, h, w}, torch::kUInt8);
    rgb_ds.read(rgb_u8.data_ptr<uint8_t>(), H5::PredType::NATIVE_UINT8);
    DepthSample s;
    s.rgb = rgb_u8.to(torch::kFloat32).div_(255.0f);
    s.gt_depth_mm = torch::empty({1, h, w}, torch::kFloat32);
    depth_ds.read(s.gt_depth_mm.data_ptr<float>(), H5::PredType::NATIVE_FLOAT);
    s.gt_depth_mm = torch::nan_to_num(s.gt_depth_mm, 0.0, 0.0, 0.0).clamp_min_(0.0f);
    s.sparse_depth_mm = torch::zeros_like(s.gt_depth_mm);
    s.K = camera.at_size(w, h);
    if (has_link(file, "intrinsics")) {
      const H5::DataSet k_ds = file.openDataSet("intrinsics");
      const auto k_dims = dims_of(k_ds);
      if (k_ds.getTypeClass() != H5T_FLOAT || k_dims.size() != 1 || k_dims[0] != 4) {
        throw DataError(path, "dataset 'intrinsics' must be 4 floats (fx, fy, cx, cy), is " + dims_text(k_dims));
      }
      double k[4];
      k_ds.read(k, H5::PredType::NATIVE_DOUBLE);
      s.K = {k[0], k[1], k[2], k[3]};
    }
    s.id = path;
    return s;
  } catch (const H5::Exception& e) {
    throw DataError(path, "HDF5 read failed (truncated or corrupt file?): " + e.getFuncName() + ": " +
                              e.getDetailMsg());
  }
}

void write_h5_frame(const std::string& path, const DepthSample& sample) {
  check_sample(sample);
  std::error_code ec;
  const auto parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throw DataError(parent.string(), "cannot create folder: " + ec.message());
  const auto k = sample.K.as_array();
  write_h5_tensors(path, {{"rgb", rgb_to_uint8_hwc(sample.rgb).permute({2, 0, 1}).contiguous()},
                          {"depth", sample.gt_depth_mm.to(torch::kCPU)[0].contiguous()},
                          {"intrinsics", torch::tensor(std::vector<double>(k.begin(), k.end()), torch::kFloat64)}});
}

void write_h5_tensors(const std::string& path, const std::vector<std::pair<std::string, torch::Tensor>>& datasets) {
  std::lock_guard<std::mutex> lock(h5_mutex());
  H5::Exception::dontPrint();
  try {
    H5::H5File file(path, H5F_ACC_TRUNC);
    for (const auto& [name, tensor] : datasets) {
      const auto t = tensor.to(torch::kCPU).contiguous();
      std::vector<hsize_t> dims(t.sizes().begin(), t.sizes().end());
      const H5::DataSpace space(static_cast<int>(dims.size()), dims.empty() ? nullptr : dims.data());
      switch (t.scalar_type()) {
        case torch::kUInt8:
          file.createDataSet(name, H5::PredType::STD_U8LE, space).write(t.data_ptr(), H5::PredType::NATIVE_UINT8);
          break;
        case torch::kInt64:
          file.createDataSet(name, H5::PredType::STD_I64LE, space).write(t.data_ptr(), H5::PredType::NATIVE_INT64);
          break;
        case torch::kFloat32:
          file.createDataSet(name, H5::PredType::IEEE_F32LE, space).write(t.data_ptr(), H5::PredType::NATIVE_FLOAT);
          break;
        case torch::kFloat64:
          file.createDataSet(name, H5::PredType::IEEE_F64LE, space).write(t.data_ptr(), H5::PredType::NATIVE_DOUBLE);
          break;
        default:
          throw DataError(path, "dataset '" + name + "': unsupported dtype " + std::string(c10::toString(t.scalar_type())));
      }
    }
  } catch (const H5::Exception& e) {
    throw DataError(path, "HDF5 write failed: " + e.getDetailMsg());
  }
}

void write_split_json(const std::string& path, const std::map<std::string, std::vector<std::string>>& splits) {
  nlohmann::json j = nlohmann::json::object();
  for (const char* key : {"train", "val", "test"}) j[key] = nlohmann::json::array();
  for (const auto& [name, files] : splits) {
    auto& list = j[name] = nlohmann::json::array();
    for (const auto& f : files) list.push_back({{"filename", f}});
  }
  std::ofstream out(path);
  out << j.dump(1) << "\n";
  if (!out) throw DataError(path, "cannot write split file");
}

std::vector<std::string> read_split_json(const std::string& path, const std::string& split) {
  std::ifstream in(path);
  if (!in) throw DataError(path, "split file not found or unreadable");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path, std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains(split)) throw DataError(path, "no split '" + split + "'");
  const auto& list = j.at(split);
  if (!list.is_array()) throw DataError(path, "split '" + split + "' must be a list");
  std::vector<std::string> files;
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& item = list[i];
    if (!item.is_object() || !item.contains("filename") || !item.at("filename").is_string()) {
      throw DataError(path, "entry " + std::to_string(i) + " of split '" + split +
                                "' must be {\"filename\": <string>}");
    }
    files.push_back(item.at("filename").get<std::string>());
  }
  return files;
}

H5ListDataset::H5ListDataset(const std::string& split_json, const std::string& split, std::string data_dir,
                             SampleProcessing processing, CameraPreset camera)
    : processing_(std::move(processing)), camera_(std::move(camera)) {
  if (data_dir.empty()) data_dir = fs::path(split_json).parent_path().string();
  for (const auto& f : read_split_json(split_json, split)) files_.push_back((fs::path(data_dir) / f).string());
}

DepthSample H5ListDataset::get(size_t index) {
  return processing_.apply(read_h5_frame(file(index), camera_), index, epoch_);
}

torch::optional<size_t> H5ListDataset::size() const { return files_.size(); }

const std::string& H5ListDataset::file(size_t index) const {
  TORCH_CHECK(index < files_.size(), "H5ListDataset: index ", index, " out of range (size ", files_.size(), ")");
  return files_[index];
}

}  // namespace endoddc::data
