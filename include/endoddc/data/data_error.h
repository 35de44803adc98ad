// The one exception type of the data layer: a file (or folder) that cannot be used, and why.
#pragma once

#include <stdexcept>
#include <string>

namespace endoddc::data {

/// A missing, truncated or malformed data file, or an unusable data folder or option.
/// what() reads "<path>: <problem>"; both parts are also available separately.
class DataError : public std::runtime_error {
 public:
  DataError(std::string path, std::string problem)
      : std::runtime_error(path + ": " + problem), path_(std::move(path)), problem_(std::move(problem)) {}

  const std::string& path() const noexcept { return path_; }
  const std::string& problem() const noexcept { return problem_; }

 private:
  std::string path_;
  std::string problem_;
};

}  // namespace endoddc::data
