// The one text form of a tensor shape used by endoddc's files, listings and messages.
#pragma once

#include <string>

#include <c10/util/ArrayRef.h>

namespace endoddc::io {

/// "[d0, d1, ...]" ("[]" for a scalar), as in the reference state_dict list; also valid JSON.
std::string format_shape(c10::IntArrayRef shape);

}  // namespace endoddc::io
