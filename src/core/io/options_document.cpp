#include "endoddc/io/options_document.h"

#include <fstream>
#include <sstream>

namespace endoddc::io {

OptionsReader::OptionsReader(const YAML::Node& node, std::string path, std::string source, std::string kind)
    : node_(node),
      present_(node.IsDefined() && !node.IsNull()),
      path_(std::move(path)),
      source_(std::move(source)),
      kind_(std::move(kind)) {
  if (present_ && !node_.IsMap()) fail("", "must be a mapping");
}

OptionsReader::~OptionsReader() noexcept(false) {
  // A moved-from reader or one unwinding for another error has nothing more to say.
  if (std::uncaught_exceptions() > 0 || !present_) return;
  for (const auto& item : node_) {
    const auto key = item.first.as<std::string>();
    if (!seen_.count(key)) fail(key, "is not a known option");
  }
}

OptionsReader OptionsReader::child(const char* key) { return OptionsReader(lookup(key), path_ + key + ".", source_, kind_); }

bool OptionsReader::has(const char* key) const {
  if (!present_) return false;
  const YAML::Node& node = node_;
  const YAML::Node child = node[key];
  return child.IsDefined() && !child.IsNull();
}

void OptionsReader::fail(const std::string& key, const std::string& what) const {
  const std::string name = path_ + key;
  throw ConfigError(source_ + ": " + kind_ + " '" + (name.empty() ? std::string("<root>") : name) + "' " + what);
}

YAML::Node OptionsReader::lookup(const char* key) {
  seen_.insert(key);
  if (!present_) return YAML::Node(YAML::NodeType::Undefined);
  // Read-only lookup through a const node: a missing key must not create one.
  const YAML::Node& node = node_;
  return node[key];
}

YAML::Node parse_options_document(const std::string& document, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(document);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not a valid YAML/JSON document: " + e.what());
  }
  if (root && !root.IsNull() && !root.IsMap()) throw ConfigError(source + ": options must be a mapping");
  return root;
}

std::string read_options_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot open options file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace endoddc::io
