// Where the tests find the project's shared material (golden tensors, reference lists).
#pragma once

#include <string>

namespace endoddc::test {

/// The shared/ folder: $ENDODDC_SHARED_DIR if set, else the folder configured at build time
/// (../shared beside the source tree).
std::string shared_dir();
/// shared_dir() + "/golden/" + file.
std::string golden_path(const std::string& file);
/// The source tree (for config/ and other shipped files).
std::string source_dir();

}  // namespace endoddc::test
