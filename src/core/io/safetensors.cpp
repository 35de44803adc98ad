#include "endoddc/io/safetensors.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "endoddc/io/shape_format.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "safetensors data is little-endian and is copied without byte swapping");

namespace endoddc::io {
namespace {

constexpr const char* kMetadataKey = "__metadata__";
constexpr size_t kHeaderLengthBytes = 8;
// Data starts 8-byte aligned after the header, as other safetensors writers do.
constexpr size_t kHeaderAlignment = 8;
constexpr size_t kNamesListedInErrors = 10;

struct DtypeInfo {
  const char* name;
  torch::Dtype dtype;
  uint64_t itemsize;
};

const std::array<DtypeInfo, 10> kDtypes{{
    {"F32", torch::kFloat32, 4},
    {"F64", torch::kFloat64, 8},
    {"F16", torch::kFloat16, 2},
    {"BF16", torch::kBFloat16, 2},
    {"I64", torch::kInt64, 8},
    {"I32", torch::kInt32, 4},
    {"I16", torch::kInt16, 2},
    {"I8", torch::kInt8, 1},
    {"U8", torch::kUInt8, 1},
    {"BOOL", torch::kBool, 1},
}};

std::string supported_dtype_list() {
  std::string list;
  for (const auto& info : kDtypes) list += (list.empty() ? "" : ", ") + std::string(info.name);
  return list;
}

const DtypeInfo* find_dtype(const std::string& name) {
  for (const auto& info : kDtypes)
    if (name == info.name) return &info;
  return nullptr;
}

const DtypeInfo* find_dtype(torch::Dtype dtype) {
  for (const auto& info : kDtypes)
    if (dtype == info.dtype) return &info;
  return nullptr;
}

[[noreturn]] void fail(const std::string& source, const std::string& problem) {
  throw TensorFileError(source + ": " + problem);
}

// Names from a file may hold anything; keep messages printable and short.
std::string shown_name(const std::string& name) {
  constexpr size_t kMaxShown = 120;
  std::string shown;
  for (size_t i = 0; i < name.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", c);
      shown += escaped;
    } else {
      shown += static_cast<char>(c);
    }
  }
  if (name.size() > kMaxShown) shown += "...";
  return "'" + shown + "'";
}

uint64_t read_le_u64(const uint8_t* bytes) {
  uint64_t value = 0;
  for (int i = 7; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

// One tensor as the header describes it, validated against the data buffer size.
struct EntrySpec {
  std::string name;
  const DtypeInfo* dtype = nullptr;
  std::vector<int64_t> shape;
  uint64_t begin = 0;
  uint64_t end = 0;
};

struct Header {
  std::vector<EntrySpec> entries;  // header order
  std::map<std::string, std::string> metadata;
};

uint64_t checked_unsigned(const nlohmann::json& value, const std::string& source, const std::string& what) {
  if (value.is_number_unsigned()) return value.get<uint64_t>();
  if (value.is_number_integer()) fail(source, what + " is negative (" + value.dump() + ")");
  if (value.is_number_float()) fail(source, what + " is not an integer or out of range (" + value.dump() + ")");
  fail(source, what + " is not a number (" + std::string(value.type_name()) + ")");
}

EntrySpec parse_entry(const std::string& name, const nlohmann::json& spec, uint64_t data_size,
                      const std::string& source) {
  const std::string tensor = "tensor " + shown_name(name);
  if (!spec.is_object()) fail(source, tensor + ": header entry is not an object");
  for (const auto& item : spec.items()) {
    const auto& key = item.key();
    if (key != "dtype" && key != "shape" && key != "data_offsets")
      fail(source, tensor + ": unknown field " + shown_name(key) + " (expected dtype, shape, data_offsets)");
  }
  EntrySpec entry;
  entry.name = name;

  const auto dtype_it = spec.find("dtype");
  if (dtype_it == spec.end()) fail(source, tensor + ": missing field 'dtype'");
  if (!dtype_it->is_string()) fail(source, tensor + ": 'dtype' is not a string");
  const auto& dtype_name = dtype_it->get_ref<const std::string&>();
  entry.dtype = find_dtype(dtype_name);
  if (entry.dtype == nullptr)
    fail(source, tensor + ": unsupported dtype " + shown_name(dtype_name) + " (supported: " + supported_dtype_list() + ")");

  const auto shape_it = spec.find("shape");
  if (shape_it == spec.end()) fail(source, tensor + ": missing field 'shape'");
  if (!shape_it->is_array()) fail(source, tensor + ": 'shape' is not an array");
  if (shape_it->size() > kMaxSafetensorsRank)
    fail(source, tensor + ": rank " + std::to_string(shape_it->size()) + " exceeds the limit of " +
                     std::to_string(kMaxSafetensorsRank));
  // numel and the largest contiguous stride (the product of max(dim, 1)) must both fit int64.
  constexpr uint64_t kInt64Max = static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
  uint64_t numel = 1;
  uint64_t stride_extent = 1;
  for (size_t d = 0; d < shape_it->size(); ++d) {
    const uint64_t dim = checked_unsigned((*shape_it)[d], source, tensor + ": shape[" + std::to_string(d) + "]");
    if (dim > kInt64Max) fail(source, tensor + ": shape[" + std::to_string(d) + "] is too large");
    if (__builtin_mul_overflow(numel, dim, &numel) ||
        __builtin_mul_overflow(stride_extent, std::max<uint64_t>(dim, 1), &stride_extent) ||
        stride_extent > kInt64Max)
      fail(source, tensor + ": shape " + shape_it->dump() + " overflows the element count");
    entry.shape.push_back(static_cast<int64_t>(dim));
  }
  uint64_t byte_count = 0;
  if (__builtin_mul_overflow(numel, entry.dtype->itemsize, &byte_count))
    fail(source, tensor + ": shape " + shape_it->dump() + " overflows the byte count");

  const auto offsets_it = spec.find("data_offsets");
  if (offsets_it == spec.end()) fail(source, tensor + ": missing field 'data_offsets'");
  if (!offsets_it->is_array() || offsets_it->size() != 2)
    fail(source, tensor + ": 'data_offsets' is not an array [begin, end]");
  entry.begin = checked_unsigned((*offsets_it)[0], source, tensor + ": data_offsets begin");
  entry.end = checked_unsigned((*offsets_it)[1], source, tensor + ": data_offsets end");
  if (entry.end < entry.begin)
    fail(source, tensor + ": data_offsets end " + std::to_string(entry.end) + " is before begin " +
                     std::to_string(entry.begin));
  if (entry.end > data_size)
    fail(source, tensor + ": data_offsets [" + std::to_string(entry.begin) + ", " + std::to_string(entry.end) +
                     "] run past the " + std::to_string(data_size) + "-byte data section (file truncated?)");
  if (entry.end - entry.begin != byte_count)
    fail(source, tensor + ": data_offsets span " + std::to_string(entry.end - entry.begin) + " bytes but " +
                     entry.dtype->name + " " + format_shape(entry.shape) + " needs " + std::to_string(byte_count));
  return entry;
}

std::map<std::string, std::string> parse_metadata(const nlohmann::json& value, const std::string& source) {
  std::map<std::string, std::string> metadata;
  if (value.is_null()) return metadata;
  if (!value.is_object()) fail(source, "'__metadata__' is not an object");
  for (const auto& item : value.items()) {
    if (!item.value().is_string())
      fail(source, "metadata value of " + shown_name(item.key()) + " is not a string (" + item.value().type_name() + ")");
    metadata.emplace(item.key(), item.value().get<std::string>());
  }
  return metadata;
}

// The data regions must tile [0, data_size) exactly, as the safetensors specification requires.
void check_tiling(const std::vector<EntrySpec>& entries, uint64_t data_size, const std::string& source) {
  std::vector<const EntrySpec*> by_offset;
  by_offset.reserve(entries.size());
  for (const auto& entry : entries) by_offset.push_back(&entry);
  std::sort(by_offset.begin(), by_offset.end(), [](const EntrySpec* a, const EntrySpec* b) {
    return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
  });
  uint64_t covered = 0;
  for (const auto* entry : by_offset) {
    if (entry->begin < covered)
      fail(source, "data of tensor " + shown_name(entry->name) + " at [" + std::to_string(entry->begin) + ", " +
                       std::to_string(entry->end) + "] overlaps the previous tensor (ending at " +
                       std::to_string(covered) + ")");
    if (entry->begin > covered)
      fail(source, "gap in the data section: bytes [" + std::to_string(covered) + ", " +
                       std::to_string(entry->begin) + ") belong to no tensor");
    covered = entry->end;
  }
  if (covered != data_size)
    fail(source, "the data section has " + std::to_string(data_size) + " bytes but the tensors cover only " +
                     std::to_string(covered) + " (trailing bytes)");
}

Header parse_header(const char* json_text, size_t json_size, uint64_t data_size, const std::string& source) {
  // nlohmann keeps the last of duplicate keys silently; the callback records the key order of the
  // top-level object and spots duplicates at any depth. Plain json (std::map) keeps lookups
  // logarithmic for large headers.
  std::vector<std::set<std::string>> open_objects;
  std::vector<std::string> top_level_keys;
  std::string duplicate;
  bool has_duplicate = false;
  const nlohmann::json::parser_callback_t callback = [&](int depth, nlohmann::json::parse_event_t event,
                                                         nlohmann::json& parsed) {
    switch (event) {
      case nlohmann::json::parse_event_t::object_start:
        open_objects.emplace_back();
        break;
      case nlohmann::json::parse_event_t::object_end:
        if (!open_objects.empty()) open_objects.pop_back();
        break;
      case nlohmann::json::parse_event_t::key: {
        const auto& key = parsed.get_ref<const std::string&>();
        if (!open_objects.empty() && !open_objects.back().insert(key).second && !has_duplicate) {
          has_duplicate = true;
          duplicate = key;
        }
        if (depth == 1) top_level_keys.push_back(key);
        break;
      }
      default:
        break;
    }
    return true;
  };
  // nlohmann's lexer takes a NUL byte for the end of the input and would ignore what follows it.
  if (std::memchr(json_text, '\0', json_size) != nullptr)
    fail(source, "the header is not valid JSON: it contains a NUL byte at offset " +
                     std::to_string(static_cast<const char*>(std::memchr(json_text, '\0', json_size)) - json_text));
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json_text, json_text + json_size, callback);
  } catch (const nlohmann::json::exception& error) {
    fail(source, std::string("the header is not valid JSON: ") + error.what());
  }
  if (!root.is_object()) fail(source, std::string("the header is not a JSON object but ") + root.type_name());
  if (has_duplicate) fail(source, "duplicate key " + shown_name(duplicate) + " in the header");

  Header header;
  header.entries.reserve(top_level_keys.size());
  for (const auto& key : top_level_keys) {
    const auto& value = root.at(key);
    if (key == kMetadataKey) {
      header.metadata = parse_metadata(value, source);
    } else {
      if (key.empty()) fail(source, "a tensor has an empty name");
      header.entries.push_back(parse_entry(key, value, data_size, source));
    }
  }
  check_tiling(header.entries, data_size, source);
  return header;
}

void check_bool_bytes(const torch::Tensor& tensor, const std::string& name, const std::string& source) {
  const auto* bytes = static_cast<const uint8_t*>(tensor.data_ptr());
  const auto count = static_cast<size_t>(tensor.numel());
  for (size_t i = 0; i < count; ++i)
    if (bytes[i] > 1)
      fail(source, "BOOL tensor " + shown_name(name) + " holds byte value " + std::to_string(bytes[i]) + " at element " +
                       std::to_string(i) + " (only 0 and 1 are valid)");
}

torch::Tensor allocate(const EntrySpec& entry) {
  return torch::empty(entry.shape, torch::TensorOptions().dtype(entry.dtype->dtype).device(torch::kCPU));
}

// ---- writing ----------------------------------------------------------------------------------

std::string json_string(const std::string& text, const std::string& source, const std::string& what) {
  try {
    return nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
  } catch (const nlohmann::json::exception&) {
    fail(source, what + " " + shown_name(text) + " is not valid UTF-8");
  }
}

struct EncodedFile {
  std::string header;                  // JSON, space-padded to kHeaderAlignment
  std::vector<torch::Tensor> payloads;  // contiguous CPU tensors, in data order
  uint64_t data_bytes = 0;
};

EncodedFile encode_plan(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                        const std::map<std::string, std::string>& metadata, const std::string& source) {
  EncodedFile plan;
  std::set<std::string> seen;
  std::string json = "{";
  bool first = true;
  if (!metadata.empty()) {
    json += std::string("\"") + kMetadataKey + "\":{";
    bool first_item = true;
    for (const auto& [key, value] : metadata) {
      json += (first_item ? "" : ",") + json_string(key, source, "metadata key") + ":" +
              json_string(value, source, "metadata value of " + shown_name(key) + ":");
      first_item = false;
    }
    json += "}";
    first = false;
  }
  for (const auto& [name, tensor] : tensors) {
    if (name.empty()) fail(source, "cannot write a tensor with an empty name");
    if (name == kMetadataKey) fail(source, "'__metadata__' cannot be used as a tensor name");
    if (!seen.insert(name).second) fail(source, "duplicate tensor name " + shown_name(name));
    if (!tensor.defined()) fail(source, "tensor " + shown_name(name) + " is undefined");
    const DtypeInfo* info = find_dtype(tensor.scalar_type());
    if (info == nullptr)
      fail(source, "tensor " + shown_name(name) + " has dtype " + std::string(c10::toString(tensor.scalar_type())) +
                       ", which safetensors files here do not support (supported: " + supported_dtype_list() + ")");
    torch::Tensor payload = tensor.detach().to(torch::kCPU).contiguous();
    const uint64_t bytes = static_cast<uint64_t>(payload.numel()) * info->itemsize;
    json += (first ? "" : ",") + json_string(name, source, "tensor name") + ":{\"dtype\":\"" + info->name +
            "\",\"shape\":" + format_shape(payload.sizes()) + ",\"data_offsets\":[" +
            std::to_string(plan.data_bytes) + "," + std::to_string(plan.data_bytes + bytes) + "]}";
    first = false;
    plan.data_bytes += bytes;
    plan.payloads.push_back(std::move(payload));
  }
  json += "}";
  json.append((kHeaderAlignment - json.size() % kHeaderAlignment) % kHeaderAlignment, ' ');
  plan.header = std::move(json);
  return plan;
}

void append_le_u64(std::vector<uint8_t>& out, uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(value >> (8 * i)));
}

std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const void* data, size_t size, const std::string& source) {
  const auto* bytes = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t written = ::write(fd, bytes, size);
    if (written < 0) {
      if (errno == EINTR) continue;
      fail(source, "write failed: " + errno_text());
    }
    bytes += written;
    size -= static_cast<size_t>(written);
  }
}

void read_exact(int fd, void* data, size_t size, uint64_t offset, const std::string& source) {
  auto* bytes = static_cast<char*>(data);
  while (size > 0) {
    const ssize_t got = ::pread(fd, bytes, size, static_cast<off_t>(offset));
    if (got < 0) {
      if (errno == EINTR) continue;
      fail(source, "read failed: " + errno_text());
    }
    if (got == 0) fail(source, "unexpected end of file (the file shrank while being read?)");
    bytes += got;
    size -= static_cast<size_t>(got);
    offset += static_cast<uint64_t>(got);
  }
}

// Closes the descriptor on every path out of read_safetensors / write_safetensors.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() { close(); }
  int get() const { return fd_; }
  int close() {
    const int result = fd_ >= 0 ? ::close(fd_) : 0;
    fd_ = -1;
    return result;
  }

 private:
  int fd_;
};

void check_header_length(uint64_t header_length, uint64_t total_size, const std::string& source) {
  if (header_length > kMaxSafetensorsHeaderBytes)
    fail(source, "header length " + std::to_string(header_length) + " exceeds the limit of " +
                     std::to_string(kMaxSafetensorsHeaderBytes) + " bytes (corrupt or not a safetensors file)");
  if (header_length > total_size - kHeaderLengthBytes)
    fail(source, "header length " + std::to_string(header_length) + " is larger than the " +
                     std::to_string(total_size - kHeaderLengthBytes) +
                     " bytes that follow it (truncated or not a safetensors file)");
}

}  // namespace

bool TensorFile::contains(const std::string& name) const { return tensors.find(name) != tensors.end(); }

const torch::Tensor& TensorFile::at(const std::string& name) const {
  const auto it = tensors.find(name);
  if (it != tensors.end()) return it->second;
  std::string listed;
  for (size_t i = 0; i < names.size() && i < kNamesListedInErrors; ++i) listed += (i ? ", " : "") + names[i];
  if (names.size() > kNamesListedInErrors) listed += ", ...";
  throw TensorFileError((source.empty() ? std::string("<tensor file>") : source) + ": no tensor named " +
                        shown_name(name) + " (it holds " + std::to_string(names.size()) + " tensors" +
                        (listed.empty() ? "" : ": " + listed) + ")");
}

std::string safetensors_dtype_name(torch::Dtype dtype) {
  const DtypeInfo* info = find_dtype(dtype);
  if (info == nullptr)
    throw TensorFileError("dtype " + std::string(c10::toString(dtype)) +
                          " has no safetensors name here (supported: " + supported_dtype_list() + ")");
  return info->name;
}

TensorFile parse_safetensors(const uint8_t* data, size_t size, const std::string& source) {
  if (size < kHeaderLengthBytes)
    fail(source, "only " + std::to_string(size) + " bytes: too short for the 8-byte header length (truncated?)");
  const uint64_t header_length = read_le_u64(data);
  check_header_length(header_length, size, source);
  const uint64_t data_size = size - kHeaderLengthBytes - header_length;
  const Header header =
      parse_header(reinterpret_cast<const char*>(data + kHeaderLengthBytes), header_length, data_size, source);
  const uint8_t* data_section = data + kHeaderLengthBytes + header_length;

  TensorFile file;
  file.source = source;
  file.metadata = header.metadata;
  file.names.reserve(header.entries.size());
  for (const auto& entry : header.entries) {
    torch::Tensor tensor = allocate(entry);
    if (entry.end > entry.begin) std::memcpy(tensor.data_ptr(), data_section + entry.begin, entry.end - entry.begin);
    if (entry.dtype->dtype == torch::kBool) check_bool_bytes(tensor, entry.name, source);
    file.names.push_back(entry.name);
    file.tensors.emplace(entry.name, std::move(tensor));
  }
  return file;
}

TensorFile read_safetensors(const std::string& path) {
  FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) fail(path, "cannot open: " + errno_text());
  struct stat info {};
  if (::fstat(fd.get(), &info) != 0) fail(path, "cannot stat: " + errno_text());
  if (!S_ISREG(info.st_mode)) fail(path, "not a regular file");
  const auto size = static_cast<uint64_t>(info.st_size);
  if (size < kHeaderLengthBytes)
    fail(path, "only " + std::to_string(size) + " bytes: too short for the 8-byte header length (truncated?)");

  uint8_t length_bytes[kHeaderLengthBytes];
  read_exact(fd.get(), length_bytes, kHeaderLengthBytes, 0, path);
  const uint64_t header_length = read_le_u64(length_bytes);
  check_header_length(header_length, size, path);
  std::string json(header_length, '\0');
  read_exact(fd.get(), json.data(), header_length, kHeaderLengthBytes, path);
  const uint64_t data_start = kHeaderLengthBytes + header_length;
  const Header header = parse_header(json.data(), json.size(), size - data_start, path);

  // Read each region straight into its tensor: no second copy of the whole file in memory.
  TensorFile file;
  file.source = path;
  file.metadata = header.metadata;
  file.names.reserve(header.entries.size());
  for (const auto& entry : header.entries) {
    torch::Tensor tensor = allocate(entry);
    if (entry.end > entry.begin)
      read_exact(fd.get(), tensor.data_ptr(), entry.end - entry.begin, data_start + entry.begin, path);
    if (entry.dtype->dtype == torch::kBool) check_bool_bytes(tensor, entry.name, path);
    file.names.push_back(entry.name);
    file.tensors.emplace(entry.name, std::move(tensor));
  }
  return file;
}

std::vector<uint8_t> encode_safetensors(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                                        const std::map<std::string, std::string>& metadata,
                                        const std::string& source) {
  const EncodedFile plan = encode_plan(tensors, metadata, source);
  std::vector<uint8_t> bytes;
  bytes.reserve(kHeaderLengthBytes + plan.header.size() + plan.data_bytes);
  append_le_u64(bytes, plan.header.size());
  bytes.insert(bytes.end(), plan.header.begin(), plan.header.end());
  for (const auto& payload : plan.payloads) {
    const auto* begin = static_cast<const uint8_t*>(payload.data_ptr());
    bytes.insert(bytes.end(), begin, begin + payload.numel() * payload.element_size());
  }
  return bytes;
}

void write_safetensors(const std::string& path, const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  const EncodedFile plan = encode_plan(tensors, metadata, path);

  const auto slash = path.find_last_of('/');
  const std::string folder = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  std::string temp_path = path + ".tmp.XXXXXX";
  FileDescriptor fd(::mkstemp(temp_path.data()));
  if (fd.get() < 0) fail(path, "cannot create a temporary file in " + folder + ": " + errno_text());
  try {
    std::vector<uint8_t> prefix;
    append_le_u64(prefix, plan.header.size());
    write_all(fd.get(), prefix.data(), prefix.size(), path);
    write_all(fd.get(), plan.header.data(), plan.header.size(), path);
    for (const auto& payload : plan.payloads)
      write_all(fd.get(), payload.data_ptr(), static_cast<size_t>(payload.numel() * payload.element_size()), path);
    if (::fchmod(fd.get(), 0644) != 0) fail(path, "cannot set permissions: " + errno_text());
    if (::fsync(fd.get()) != 0) fail(path, "fsync failed: " + errno_text());
    if (fd.close() != 0) fail(path, "close failed: " + errno_text());
    if (::rename(temp_path.c_str(), path.c_str()) != 0) fail(path, "cannot rename the temporary file: " + errno_text());
  } catch (...) {
    fd.close();
    ::unlink(temp_path.c_str());
    throw;
  }
  // Make the rename itself durable; a failure here leaves a complete file, so it is not an error.
  FileDescriptor dir(::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() >= 0) ::fsync(dir.get());
}

}  // namespace endoddc::io
