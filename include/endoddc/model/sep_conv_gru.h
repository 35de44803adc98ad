// Separable ConvGRU (RAFT): a horizontal (1x5) then a vertical (5x1) GRU pass.
#pragma once

#include <torch/torch.h>

namespace endoddc::model {

/// h [B,hidden,h,w], x [B,input,h,w] -> new h [B,hidden,h,w]. Each pass:
/// z = σ(Wz[h;x]), r = σ(Wr[h;x]), q = tanh(Wq[r⊙h;x]), h = (1-z)⊙h + z⊙q.
class SepConvGruImpl : public torch::nn::Module {
 public:
  SepConvGruImpl(int64_t hidden_dim, int64_t input_dim);
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& x);

 private:
  torch::nn::Conv2d convz1_{nullptr}, convr1_{nullptr}, convq1_{nullptr};
  torch::nn::Conv2d convz2_{nullptr}, convr2_{nullptr}, convq2_{nullptr};
};
TORCH_MODULE(SepConvGru);

}  // namespace endoddc::model
