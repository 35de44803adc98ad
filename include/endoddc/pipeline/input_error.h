// The one exception type of the completion pipeline's inputs.
#pragma once

#include <stdexcept>
#include <string>

namespace endoddc::pipeline {

/// A frame the pipeline cannot complete: wrong sizes or encodings, non-finite or negative depth,
/// zero focal length, no sparse point at all. what() names the problem and the offending value, so
/// a caller (the nodelet) can log it and drop the frame.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace endoddc::pipeline
