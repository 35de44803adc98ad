#include "support/shared_paths.h"

#include <cstdlib>

namespace endoddc::test {

std::string shared_dir() {
  if (const char* env = std::getenv("ENDODDC_SHARED_DIR"); env != nullptr && *env != '\0') return env;
  return ENDODDC_SHARED_DIR;
}

std::string golden_path(const std::string& file) { return shared_dir() + "/golden/" + file; }

std::string source_dir() { return ENDODDC_SOURCE_DIR; }

}  // namespace endoddc::test
