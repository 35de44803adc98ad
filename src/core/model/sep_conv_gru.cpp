#include "endoddc/model/sep_conv_gru.h"

namespace endoddc::model {

namespace nn = torch::nn;

namespace {
torch::Tensor gru_pass(const torch::Tensor& h, const torch::Tensor& x, nn::Conv2d& convz, nn::Conv2d& convr,
                       nn::Conv2d& convq) {
  const auto hx = torch::cat({h, x}, 1);
  const auto z = torch::sigmoid(convz->forward(hx));
  const auto r = torch::sigmoid(convr->forward(hx));
  const auto q = torch::tanh(convq->forward(torch::cat({r * h, x}, 1)));
  return (1 - z) * h + z * q;
}
}  // namespace

SepConvGruImpl::SepConvGruImpl(int64_t hidden_dim, int64_t input_dim) {
  const int64_t in = hidden_dim + input_dim;
  auto horizontal = [&] {
    return nn::Conv2d(nn::Conv2dOptions(in, hidden_dim, {1, 5}).padding(std::vector<int64_t>{0, 2}));
  };
  auto vertical = [&] {
    return nn::Conv2d(nn::Conv2dOptions(in, hidden_dim, {5, 1}).padding(std::vector<int64_t>{2, 0}));
  };
  convz1_ = register_module("convz1", horizontal());
  convr1_ = register_module("convr1", horizontal());
  convq1_ = register_module("convq1", horizontal());
  convz2_ = register_module("convz2", vertical());
  convr2_ = register_module("convr2", vertical());
  convq2_ = register_module("convq2", vertical());
}

torch::Tensor SepConvGruImpl::forward(const torch::Tensor& h, const torch::Tensor& x) {
  TORCH_CHECK(h.dim() == 4 && x.dim() == 4 && h.size(0) == x.size(0) && h.size(2) == x.size(2) &&
                  h.size(3) == x.size(3),
              "SepConvGru: h ", h.sizes(), " and x ", x.sizes(), " must share batch and grid");
  const auto horizontal = gru_pass(h, x, convz1_, convr1_, convq1_);
  return gru_pass(horizontal, x, convz2_, convr2_, convq2_);
}

}  // namespace endoddc::model
