// The error of every configuration: option documents (YAML/JSON), command-line values, devices.
#pragma once

#include <stdexcept>
#include <string>

namespace endoddc::io {

/// Thrown for unreadable files, malformed documents, unknown keys and invalid values; what() names
/// the source and the option.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace endoddc::io
