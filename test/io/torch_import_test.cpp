// Import of torch.save checkpoints: fixtures are written at test time with torch::pickle_save (the same
// zip format as Python's torch.save) or, for Python objects, with a hand-written pickle in a torch zip.
#include "endoddc/io/torch_import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <caffe2/serialize/inline_container.h>
#include <torch/serialize.h>

namespace endoddc::io {
namespace {

namespace fs = std::filesystem;

class ImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() / ("endoddc_torch_import_" + std::to_string(::getpid()));
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  std::string write_bytes(const std::string& name, const std::vector<char>& bytes) const {
    const std::string path = (folder_ / name).string();
    std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
  }
  std::string save(const std::string& name, const torch::IValue& value) const {
    return write_bytes(name, torch::pickle_save(value));
  }
  // A torch zip archive whose data.pkl is the given pickle (no tensors).
  std::string save_raw_pickle(const std::string& name, const std::string& pickle) const {
    std::vector<char> bytes;
    {
      caffe2::serialize::PyTorchStreamWriter writer([&bytes](const void* data, size_t size) {
        bytes.insert(bytes.end(), static_cast<const char*>(data), static_cast<const char*>(data) + size);
        return size;
      });
      writer.writeRecord("data.pkl", pickle.data(), pickle.size());
      writer.writeEndOfFile();
    }
    return write_bytes(name, bytes);
  }

  fs::path folder_;
};

c10::impl::GenericDict any_dict() { return c10::impl::GenericDict(c10::StringType::get(), c10::AnyType::get()); }

c10::impl::GenericDict tensor_dict(const std::vector<std::pair<std::string, torch::Tensor>>& entries) {
  c10::impl::GenericDict dict(c10::StringType::get(), c10::TensorType::get());
  for (const auto& [name, tensor] : entries) dict.insert(name, tensor);
  return dict;
}

std::string error_of(const std::string& path) {
  try {
    import_torch_checkpoint(path);
  } catch (const TensorFileError& error) {
    return error.what();
  }
  return "";
}

void expect_error(const std::string& path, const std::vector<std::string>& fragments) {
  const std::string message = error_of(path);
  ASSERT_FALSE(message.empty()) << "imported " << path;
  EXPECT_NE(message.find(path), std::string::npos) << message;
  for (const auto& fragment : fragments) EXPECT_NE(message.find(fragment), std::string::npos) << fragment << " not in: " << message;
}

TEST_F(ImportTest, PickleSaveOutputReadsBack) {
  // The fixture format itself: what pickle_save writes, pickle_load reads.
  const torch::Tensor weight = torch::randn({3, 2});
  const torch::IValue loaded = torch::pickle_load(torch::pickle_save(tensor_dict({{"w", weight}})));
  ASSERT_TRUE(loaded.isGenericDict());
  EXPECT_TRUE(torch::equal(loaded.toGenericDict().at("w").toTensor(), weight));
}

TEST_F(ImportTest, PlainDictOfTensorsKeepsOrderAndValues) {
  torch::manual_seed(1);
  const std::vector<std::pair<std::string, torch::Tensor>> entries = {
      {"backbone.conv1.weight", torch::randn({4, 3, 3, 3})},
      {"backbone.bn.num_batches_tracked", torch::tensor(int64_t{12})},
      {"a.bias", torch::randn({4}, torch::kFloat64)},
      {"mask", torch::tensor({true, false})},
      {"half", torch::randn({2}).to(torch::kFloat16)}};
  const TensorFile file = import_torch_checkpoint(save("plain.pt", tensor_dict(entries)));
  ASSERT_EQ(file.names.size(), entries.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    EXPECT_EQ(file.names[i], entries[i].first);
    const torch::Tensor& tensor = file.at(entries[i].first);
    EXPECT_EQ(tensor.scalar_type(), entries[i].second.scalar_type());
    EXPECT_TRUE(torch::equal(tensor, entries[i].second)) << entries[i].first;
  }
  EXPECT_TRUE(file.metadata.empty());
  EXPECT_EQ(file.source, (folder_ / "plain.pt").string());
}

TEST_F(ImportTest, NetEntryIsTheStateDictAndOtherEntriesAreIgnored) {
  const torch::Tensor weight = torch::randn({2, 2});
  auto checkpoint = any_dict();
  checkpoint.insert("epoch", int64_t{30});
  checkpoint.insert("net", tensor_dict({{"update_block.gru.convz1.weight", weight}}));
  checkpoint.insert("optimizer_lr", 1e-3);
  checkpoint.insert("stray", torch::zeros({1}));  // a tensor beside "net" is not part of the model
  const TensorFile file = import_torch_checkpoint(save("net.pt", checkpoint));
  EXPECT_EQ(file.names, std::vector<std::string>{"update_block.gru.convz1.weight"});
  EXPECT_TRUE(torch::equal(file.at("update_block.gru.convz1.weight"), weight));
}

TEST_F(ImportTest, StateDictEntryIsAcceptedToo) {
  auto checkpoint = any_dict();
  checkpoint.insert("state_dict", tensor_dict({{"x", torch::ones({1})}}));
  EXPECT_EQ(import_torch_checkpoint(save("sd.pt", checkpoint)).names, std::vector<std::string>{"x"});
}

TEST_F(ImportTest, DataParallelPrefixIsStripped) {
  auto checkpoint = any_dict();
  checkpoint.insert("net", tensor_dict({{"module.backbone.conv.weight", torch::ones({2})},
                                        {"module.prop_layer.offset_3x3", torch::zeros({1})},
                                        {"plain.bias", torch::zeros({3})},
                                        {"mymodule.weight", torch::zeros({3})}}));
  const TensorFile file = import_torch_checkpoint(save("dp.pt", checkpoint));
  EXPECT_EQ(file.names, (std::vector<std::string>{"backbone.conv.weight", "prop_layer.offset_3x3", "plain.bias",
                                                  "mymodule.weight"}));
  expect_error(save("dup.pt", tensor_dict({{"module.a", torch::ones({1})}, {"a", torch::ones({1})}})),
               {"'a' appears twice"});
}

TEST_F(ImportTest, NonTensorOuterEntriesAreSkipped) {
  auto checkpoint = any_dict();
  checkpoint.insert("epoch", int64_t{3});
  checkpoint.insert("w", torch::ones({2}));
  checkpoint.insert("name", std::string("run-1"));
  EXPECT_EQ(import_torch_checkpoint(save("mixed.pt", checkpoint)).names, std::vector<std::string>{"w"});
}

TEST_F(ImportTest, TensorsOwnContiguousMemory) {
  const torch::Tensor base = torch::arange(6, torch::kFloat32).reshape({2, 3});
  const TensorFile file = import_torch_checkpoint(save("views.pt", tensor_dict({{"t", base.t()}, {"b", base}})));
  EXPECT_TRUE(file.at("t").is_contiguous());
  EXPECT_TRUE(torch::equal(file.at("t"), base.t()));
  EXPECT_NE(file.at("t").data_ptr(), file.at("b").data_ptr());
}

TEST_F(ImportTest, ContentThatIsNotAStateDict) {
  expect_error(save("list.pt", c10::List<int64_t>({1, 2})), {"not a dict of tensors", "torch.save({k: v"});
  auto bad_net = any_dict();
  bad_net.insert("net", int64_t{5});
  expect_error(save("badnet.pt", bad_net), {"'net' entry is of type Int", "not a dict"});
  auto non_tensor = any_dict();
  auto inner = any_dict();
  inner.insert("w", torch::ones({1}));
  inner.insert("note", std::string("x"));
  non_tensor.insert("net", inner);
  expect_error(save("nontensor.pt", non_tensor), {"entry 'note' is of type String, not a tensor"});
  auto empty = any_dict();
  empty.insert("epoch", int64_t{1});
  expect_error(save("empty.pt", empty), {"holds no tensors"});
  expect_error(save("complex.pt", tensor_dict({{"c", torch::zeros({2}, torch::kComplexFloat)}})),
               {"tensor 'c'", "supported: F32"});
}

TEST_F(ImportTest, FileThatIsNotACheckpoint) {
  const std::string text = "{\"not\": \"a checkpoint\"}\n";
  expect_error(write_bytes("text.pt", std::vector<char>(text.begin(), text.end())), {"not a torch.save checkpoint"});
  expect_error(write_bytes("empty_file.pt", {}), {"not a torch.save checkpoint"});
  expect_error(write_bytes("legacy.pt", {'\x80', '\x02', '\x8a', '\x0a'}), {"legacy", "PyTorch >= 1.6"});
  expect_error((folder_ / "missing.pt").string(), {"cannot open"});
}

TEST_F(ImportTest, TruncatedCheckpoint) {
  const std::vector<char> good = torch::pickle_save(tensor_dict({{"w", torch::randn({64})}}));
  ASSERT_GT(good.size(), 100u);
  for (const size_t size : {good.size() / 2, good.size() - 10, size_t{10}}) {
    SCOPED_TRACE(size);
    const std::string path =
        write_bytes("cut" + std::to_string(size) + ".pt", std::vector<char>(good.begin(), good.begin() + size));
    expect_error(path, {"corrupt or truncated"});
  }
}

// A pickle (protocol 2) of {"args": argparse.Namespace()}: what training scripts save beside "net".
std::string namespace_pickle() {
  std::string p = "\x80\x02}";                             // PROTO 2, EMPTY_DICT
  p += std::string("X\x04\x00\x00\x00", 5) + "args";       // BINUNICODE "args"
  p += "cargparse\nNamespace\n)\x81}b";                    // GLOBAL, EMPTY_TUPLE, NEWOBJ, EMPTY_DICT, BUILD
  p += "s.";                                               // SETITEM, STOP
  return p;
}

// A pickle of {"net": collections.OrderedDict()}: a Python state_dict() is an OrderedDict.
std::string ordered_dict_pickle() {
  std::string p = "\x80\x02}";
  p += std::string("X\x03\x00\x00\x00", 5) + "net";
  p += "ccollections\nOrderedDict\n)R";  // GLOBAL, EMPTY_TUPLE, REDUCE
  p += std::string("(X\x01\x00\x00\x00", 6) + "a" + "K\x01u";  // MARK "a" 1 SETITEMS
  p += "s.";
  return p;
}

TEST_F(ImportTest, PythonObjectsGiveTheExportRecipe) {
  for (const auto& [name, pickle] : {std::pair{"namespace.pt", namespace_pickle()},
                                     std::pair{"ordered_dict.pt", ordered_dict_pickle()}}) {
    SCOPED_TRACE(name);
    expect_error(save_raw_pickle(name, pickle),
                 {"cannot unpickle", "torch.save({k: v for k, v in ckpt['net'].items()}, 'weights.pt')", "JSON"});
  }
}

}  // namespace
}  // namespace endoddc::io
