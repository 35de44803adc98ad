// Translation unit that owns the precompiled libtorch header.
#include <torch/torch.h>
