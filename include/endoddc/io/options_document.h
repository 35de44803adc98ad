// One schema per options struct, for YAML files, the JSON kept in weight files and summaries.
//
// Every options struct (model, diffusion, pipeline, trainer, evaluator, ROS) lists its fields once,
// in a free function found by argument-dependent lookup:
//
//     template <typename V> void visit(V& v, MyOptions& o) {
//       v.field("threads", o.threads);
//       v.enum_field("mode", o.mode, parse_mode);   // to_string(o.mode) found by ADL
//       visit_child(v, "nested", o.nested);          // the mapping `nested:` through o.nested's visit()
//     }
//
// The same visit() drives OptionsReader (YAML or JSON text -> struct; unknown keys, wrong types and
// bad enum values are ConfigError naming the source and the dotted key) and OptionsWriter (struct ->
// JSON object), so reading and writing can never list different fields. A key absent from the
// document keeps the struct's value (its default).
#pragma once

#include <array>
#include <cstddef>
#include <exception>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "endoddc/io/config_error.h"

namespace endoddc::io {

using OrderedJson = nlohmann::ordered_json;

/// Walks a YAML mapping, applying known keys and rejecting unknown ones (checked when the reader
/// goes out of scope, so every visit() of the mapping has had its say).
class OptionsReader {
 public:
  /// `kind` names the document in messages ("model option", "pipeline option", ...).
  OptionsReader(const YAML::Node& node, std::string path, std::string source, std::string kind);
  ~OptionsReader() noexcept(false);
  OptionsReader(OptionsReader&&) = default;

  template <typename T>
  void field(const char* key, T& value) {
    const YAML::Node child = lookup(key);
    if (!child.IsDefined() || child.IsNull()) return;
    try {
      value = child.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, "has the wrong type");
    }
  }
  template <typename T, std::size_t N>
  void field(const char* key, std::array<T, N>& value) {
    std::vector<T> list(value.begin(), value.end());
    field(key, list);
    if (list.size() != N) fail(key, "must have " + std::to_string(N) + " entries");
    std::copy(list.begin(), list.end(), value.begin());
  }
  /// An enum read by its lower-case name; `parse` throws std::invalid_argument for an unknown one.
  template <typename E>
  void enum_field(const char* key, E& value, E (*parse)(const std::string&)) {
    std::string text = to_string(value);
    field(key, text);
    try {
      value = parse(text);
    } catch (const std::invalid_argument& e) {
      fail(key, std::string("has an invalid value: ") + e.what());
    }
  }
  OptionsReader child(const char* key);
  /// Whether the document has this key (e.g. to know if a preset was named).
  bool has(const char* key) const;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  YAML::Node lookup(const char* key);

  YAML::Node node_;
  bool present_;
  std::string path_;
  std::string source_;
  std::string kind_;
  std::set<std::string> seen_;
};

/// Writes every visited field into a JSON object.
class OptionsWriter {
 public:
  explicit OptionsWriter(OrderedJson& json) : json_(json) {}
  template <typename T>
  void field(const char* key, T& value) {
    json_[key] = value;
  }
  template <typename E>
  void enum_field(const char* key, E& value, E (*)(const std::string&)) {
    json_[key] = to_string(value);
  }
  OptionsWriter child(const char* key) { return OptionsWriter(json_[key]); }
  bool has(const char*) const { return true; }

 private:
  OrderedJson& json_;
};

/// A child mapping visited by its own struct's visit(): `auto child = v.child(key); visit(child,
/// value);` in one call, for OptionsReader and OptionsWriter alike. Call it unqualified from a
/// visit() template: V makes argument-dependent lookup find it here, so a header declaring options
/// need not include this one. visit() is found the same way, in T's namespace (a child struct of
/// another component, e.g. pipeline::PipelineOptions under a ROS struct). A reader's child checks
/// its unknown keys when it goes out of scope, that is before visit_child returns.
template <typename V, typename T>
void visit_child(V& v, const char* key, T& value) {
  auto child = v.child(key);
  visit(child, value);
}

/// Parses YAML or JSON text (JSON is YAML); the root must be a mapping or empty. ConfigError
/// otherwise, naming `source`.
YAML::Node parse_options_document(const std::string& document, const std::string& source);
/// The text of an options file; ConfigError naming the path if it cannot be read.
std::string read_options_file(const std::string& path);

/// Applies a parsed document to `options` through its visit(). ConfigError for unknown keys, wrong
/// types and bad values.
template <typename Options>
void read_options(const YAML::Node& root, const std::string& source, const std::string& kind, Options& options) {
  OptionsReader reader(root, "", source, kind);
  visit(reader, options);
}

/// Every field of `options` as one JSON object.
template <typename Options>
OrderedJson write_options(const Options& options) {
  OrderedJson json = OrderedJson::object();
  OptionsWriter writer(json);
  Options copy = options;
  visit(writer, copy);
  return json;
}

}  // namespace endoddc::io
