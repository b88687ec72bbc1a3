// Stage 1 of SuperNCN: a VGG-style encoder with a keypoint decoder at 1/8 and a descriptor decoder at 1/16.
// Thread-safety: a module may run forward passes from one thread at a time.
#pragma once

#include <torch/torch.h>

namespace superncn {

struct FeatureNetworkOptions {
  // Width of the full-resolution stem (conv1a/b); the paper uses 64, 32 costs half (BUDGET.md).
  int stem_channels = 32;
  // BatchNorm after every 3x3 conv (encoder and both decoders' first conv; the output 1x1 convs stay free), as in
  // SuperPoint's training: without it a detector trained from scratch does not localise (model card). Off in
  // checkpoints from before v7.
  bool batch_norm = false;
  // The keypoint decoder reads a conv3 block of its own (KeypointBranch) instead of the features_8 the descriptors
  // come from: a one-pass keypoint detector distilled beside frozen descriptors (training/keypoint_distillation.h).
  bool keypoint_branch = false;

  void Check() const;
};

// conv1a/b (1->s->s), pool, conv2a/b (s->64->64), pool, conv3a/b (64->128->128), pool  -> features_8  [B,128,H/8,W/8]
// conv4a/b (128->256->256), pool                                                    -> features_16 [B,256,H/16,W/16]
// Every conv is followed (with batch_norm, by a BatchNorm2d named bn<conv>, then) by a ReLU.
struct EncoderOutput {
  torch::Tensor features_8;
  torch::Tensor features_16;
  torch::Tensor block;         // block_features at forward's block_stride, from the same pass (undefined for 0)
  torch::Tensor pooled_conv2;  // [B, 64, H/4, W/4], the conv3 block's input, when forward is asked for it
};

class EncoderImpl : public torch::nn::Module {
 public:
  explicit EncoderImpl(const FeatureNetworkOptions& options);
  // image: [B, 1, H, W] grey in [0, 1], H and W multiples of 16; block_stride 1, 2 or 4 also returns that block's
  // features (block_features), 0 none.
  EncoderOutput forward(const torch::Tensor& image, int block_stride = 0, bool keep_pooled_conv2 = false);
  // features_8 alone (conv1-conv3: what the keypoint decoder needs), [B, 128, H/8, W/8].
  torch::Tensor features_8(const torch::Tensor& image);
  // The last conv of each block before its pool, the dense features of keypoint refinement: stride 1 (conv1b,
  // [B, s, H, W]), 2 (conv2b, [B, 64, H/2, W/2]) or 4 (conv3b, [B, 128, H/4, W/4]).
  torch::Tensor block_features(const torch::Tensor& image, int stride);
  // Inference only: folds each BatchNorm's running statistics and affine into the conv before it and drops it from
  // the forward pass (the same function as eval(), one pass over each activation fewer). The registered BatchNorms
  // keep their old values, so the module no longer matches its parameters: never train or save it afterwards.
  void FoldBatchNormForInference();

 private:
  // The blocks up to the one at `last_stride` (1, 2 or 4), its features returned; the block at capture_stride (0:
  // none) also stored in *captured.
  torch::Tensor Blocks(const torch::Tensor& image, int last_stride, int capture_stride, torch::Tensor* captured,
                       torch::Tensor* pooled_conv2 = nullptr);

  torch::nn::Conv2d conv1a{nullptr}, conv1b{nullptr}, conv2a{nullptr}, conv2b{nullptr};
  torch::nn::Conv2d conv3a{nullptr}, conv3b{nullptr}, conv4a{nullptr}, conv4b{nullptr};
  // Empty holders without batch_norm.
  torch::nn::BatchNorm2d bn1a{nullptr}, bn1b{nullptr}, bn2a{nullptr}, bn2b{nullptr};
  torch::nn::BatchNorm2d bn3a{nullptr}, bn3b{nullptr}, bn4a{nullptr}, bn4b{nullptr};
};
TORCH_MODULE(Encoder);

// From features_8 [B,128,H/8,W/8]: conv 3x3 128->256 (+ BatchNorm) + ReLU, conv 1x1 256->65.
class KeypointDecoderImpl : public torch::nn::Module {
 public:
  explicit KeypointDecoderImpl(bool batch_norm);
  // Logits over the 64 pixels of each 8x8 cell + dustbin: [B, 65, H/8, W/8].
  torch::Tensor forward(const torch::Tensor& features_8);
  // Folds its BatchNorms into their convs (EncoderImpl::FoldBatchNormForInference).
  void FoldBatchNormForInference();

 private:
  torch::nn::Conv2d conv_a{nullptr}, conv_b{nullptr};
  torch::nn::BatchNorm2d bn_a{nullptr};
};
TORCH_MODULE(KeypointDecoder);

// The keypoint branch: a conv3 block of its own (conv3a/b 64->128->128 at 1/4, with BatchNorm as the encoder's) and
// its pool, from the encoder's conv2b features pooled to 1/4 [B, 64, H/4, W/4] -> [B, 128, H/8, W/8] for the
// keypoint decoder. Its tensors are named as the encoder's conv3 block's, so a student trained in the encoder's
// conv3 copies over by name.
class KeypointBranchImpl : public torch::nn::Module {
 public:
  explicit KeypointBranchImpl(bool batch_norm);
  torch::Tensor forward(const torch::Tensor& pooled_conv2);
  // Folds its BatchNorms into their convs (EncoderImpl::FoldBatchNormForInference).
  void FoldBatchNormForInference();

 private:
  torch::nn::Conv2d conv3a{nullptr}, conv3b{nullptr};
  torch::nn::BatchNorm2d bn3a{nullptr}, bn3b{nullptr};
};
TORCH_MODULE(KeypointBranch);

// Softmax over the 65 channels, dustbin dropped, depth-to-space: [B,65,h,w] logits -> [B,1,8h,8w] probabilities.
torch::Tensor KeypointLogitsToProbability(const torch::Tensor& logits);

// From features_16 [B,256,H/16,W/16]: conv 3x3 256->256 (+ BatchNorm) + ReLU, conv 1x1 256->256, L2-normalised over
// channels.
class DescriptorDecoderImpl : public torch::nn::Module {
 public:
  explicit DescriptorDecoderImpl(bool batch_norm);
  torch::Tensor forward(const torch::Tensor& features_16);  // [B, 256, H/16, W/16], unit norm per cell
  // Folds its BatchNorms into their convs (EncoderImpl::FoldBatchNormForInference).
  void FoldBatchNormForInference();

 private:
  torch::nn::Conv2d conv_a{nullptr}, conv_b{nullptr};
  torch::nn::BatchNorm2d bn_a{nullptr};
};
TORCH_MODULE(DescriptorDecoder);

// Channels of the descriptor map (NC's input) and of the 1/8 encoder features (the fine merge descriptors).
inline constexpr int kDescriptorChannels = 256;
inline constexpr int kFineFeatureChannels = 128;

struct FeatureNetworkOutput {
  torch::Tensor keypoint_logits;  // [B, 65, H/8, W/8]
  torch::Tensor features_8;       // [B, 128, H/8, W/8] (encoder, for the domain classifier and fine matching)
  torch::Tensor features_16;      // [B, 256, H/16, W/16] (encoder output)
  torch::Tensor descriptors;      // [B, 256, H/16, W/16], unit norm
  torch::Tensor dense;            // dense_features at forward's dense_stride (undefined for 0)
};

// With batch_norm, train() normalises by each batch's statistics and updates the running ones; eval() (inference, and
// stage 2 on frozen features) uses the running statistics.
class FeatureNetworkImpl : public torch::nn::Module {
 public:
  explicit FeatureNetworkImpl(const FeatureNetworkOptions& options);
  // image [B, 1, H, W]; dense_stride 1, 2, 4 or 8 also returns dense_features at that stride from the same pass.
  FeatureNetworkOutput forward(const torch::Tensor& image, int dense_stride = 0);
  // The keypoint logits alone, [B, 65, H/8, W/8], without the 1/16 layers (~30 % less compute; with a keypoint
  // branch, without the encoder's conv3 block too): the extra passes of homographic adaptation need nothing else.
  torch::Tensor keypoint_logits(const torch::Tensor& image);
  // The same with no gradient into the encoder: training the keypoint decoder alone on a trained encoder.
  torch::Tensor keypoint_logits_on_frozen_encoder(const torch::Tensor& image);
  // The keypoint decoder alone on encoder features_8 [B, 128, H/8, W/8] computed before (a distillation's cache);
  // throws std::invalid_argument for a network with a keypoint branch (its decoder does not read features_8).
  torch::Tensor keypoint_logits_of_features_8(const torch::Tensor& features_8);
  // The keypoint branch and the keypoint decoder on conv2b's features pooled to 1/4, [B, 64, H/4, W/4] (a cache of
  // the frozen blocks below) -> [B, 65, H/8, W/8]; throws std::invalid_argument without a branch.
  torch::Tensor keypoint_logits_of_pooled_conv2(const torch::Tensor& pooled_conv2);
  // The encoder's dense features at `stride` 1, 2, 4 (EncoderImpl::block_features) or 8 (features_8); throws
  // std::invalid_argument for another stride.
  torch::Tensor dense_features(const torch::Tensor& image, int stride);
  // Folds every BatchNorm into its conv, inference only (EncoderImpl::FoldBatchNormForInference).
  void FoldBatchNormForInference();
  // Stores every conv's weights channels-last ([O, I, k, k] in NHWC order), inference only: the CPU convolutions
  // (oneDNN) then run in that layout and their outputs follow it; values equal up to float rounding. Code that reads
  // an output's memory makes it contiguous first.
  void ToChannelsLastForInference();
  const FeatureNetworkOptions& options() const { return options_; }

 private:
  // The encoder's conv2b features pooled to 1/4, [B, 64, H/4, W/4] (the keypoint branch's input).
  torch::Tensor PooledConv2(const torch::Tensor& image);

  FeatureNetworkOptions options_;
  Encoder encoder{nullptr};
  KeypointDecoder keypoint_decoder{nullptr};
  DescriptorDecoder descriptor_decoder{nullptr};
  KeypointBranch keypoint_branch{nullptr};  // with options.keypoint_branch
};
TORCH_MODULE(FeatureNetwork);

// Bilinear samples of a [1, C, h, w] map of a W x H image at network pixel positions xy ([N, 2] row-major, pixel
// centres at integers; grid_sample with align_corners = false), L2-normalised: -> [N, C] on map's device,
// differentiable. The one sampler of the merge descriptors, shared by the matcher and the training loss that trains
// them, so the loss reads exactly what the merge reads.
torch::Tensor SampleUnitDescriptors(const torch::Tensor& map, const std::vector<float>& xy, int W, int H);

// Throws std::invalid_argument naming `what` unless t has `dims` dimensions and the given sizes (-1 = any).
void CheckShape(const torch::Tensor& t, const std::vector<int64_t>& sizes, const char* what);

}  // namespace superncn
