// A 4D convolution ("same" zero padding, odd kernel) for correlation volumes [B, C, hA, wA, hB, wB].
//
// Computed as k batched conv3d calls over (wA, hB, wB) with the hA rows as batch, whose outputs are summed with a
// shift along hA: no padded copy of the input, and the input is processed in chunks of hA rows so that the
// temporaries stay bounded (NCNet's reference loops over slices and copies a padded input).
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
  int in_channels_, out_channels_, kernel_size_;
  int64_t max_chunk_elements_;  // bound on the elements of one chunk's output
};
TORCH_MODULE(Conv4d);

// The textbook definition, one output element at a time (for tests only: very slow).
torch::Tensor Conv4dReference(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

}  // namespace superncn
