// The one exception type of the evaluation layer's own failures.
#pragma once

#include <stdexcept>
#include <string>

namespace endoddc::eval {

/// An evaluation that produced nothing (no frame evaluated), an invalid evaluator option, or a
/// report or panel file that cannot be written. what() says which and why.
class EvalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace endoddc::eval
