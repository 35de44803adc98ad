#include "endoddc/io/shape_format.h"

namespace endoddc::io {

std::string format_shape(c10::IntArrayRef shape) {
  std::string text = "[";
  for (size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + "]";
}

}  // namespace endoddc::io
