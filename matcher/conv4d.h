// A 4D convolution ("same" zero padding, odd kernel) for correlation volumes [B, C, hA, wA, hB, wB].
//
// Inference: one conv2d over (hB, wB) with (hA, wA) in the batch. Cin <= Cout: the k^2 shifts over (hA, wA) are
// stacked as input channels; Cin > Cout: the k^2 (a, c) taps are output channels, summed with shifts afterwards
// (each about 2x faster than conv3d with libtorch 1.13 on CPU, where 1- or 16-channel conv3d is slow). Both run in
// chunks of hA rows so the temporaries stay below max_chunk_elements.
// Training (autograd on): k batched conv3d calls over (wA, hB, wB) with the hA rows as batch, summed with a shift
// along hA, whose backward is libtorch's own (NCNet's reference loops over slices and copies a padded input).
#pragma once

#include <torch/torch.h>

namespace superncn {

class Conv4dImpl : public torch::nn::Module {
 public:
  Conv4dImpl(int in_channels, int out_channels, int kernel_size, int64_t max_chunk_elements = 64 << 20);
  // x: [B, Cin, hA, wA, hB, wB] -> [B, Cout, hA, wA, hB, wB]
  torch::Tensor forward(const torch::Tensor& x);

  torch::Tensor weight;  // [Cout, Cin, k, k, k, k]
  torch::Tensor bias;    // [Cout]

 private:
  torch::Tensor ForwardConv3d(const torch::Tensor& x) const;
  torch::Tensor ForwardConv2d(const torch::Tensor& x) const;

  int in_channels_, out_channels_, kernel_size_;
  int64_t max_chunk_elements_;  // bound on the elements of one chunk's temporaries
};
TORCH_MODULE(Conv4d);

// The textbook definition, one output element at a time (for tests only: very slow).
torch::Tensor Conv4dReference(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

}  // namespace superncn
