// RAII: true float32 on a GPU while alive (no TF32 in cuDNN convolutions or cuBLAS products, which
// round to 10 bits), the previous settings restored even when a test fails part-way.
#pragma once

#include <ATen/Context.h>

namespace endoddc::test {

class Tf32Off {
 public:
  Tf32Off() : cudnn_(at::globalContext().allowTF32CuDNN()), cublas_(at::globalContext().allowTF32CuBLAS()) {
    at::globalContext().setAllowTF32CuDNN(false);
    at::globalContext().setAllowTF32CuBLAS(false);
  }
  ~Tf32Off() {
    at::globalContext().setAllowTF32CuDNN(cudnn_);
    at::globalContext().setAllowTF32CuBLAS(cublas_);
  }
  Tf32Off(const Tf32Off&) = delete;
  Tf32Off& operator=(const Tf32Off&) = delete;

 private:
  bool cudnn_;
  bool cublas_;
};

}  // namespace endoddc::test
