#include "matcher/feature_network.h"

#include <sstream>
#include <stdexcept>

namespace superncn {
namespace {

torch::nn::Conv2d Conv(int in, int out, int k) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k).padding(k / 2));
}

// A BatchNorm2d registered as `name` when `on`, else an empty holder (the module tree, and so the checkpoint, of a
// network without BatchNorm is unchanged).
torch::nn::BatchNorm2d MaybeBatchNorm(torch::nn::Module* owner, const std::string& name, int channels, bool on) {
  return on ? owner->register_module(name, torch::nn::BatchNorm2d(channels)) : torch::nn::BatchNorm2d{nullptr};
}

// conv, then its BatchNorm when there is one, then ReLU in place (neither backward reads the tensor it overwrites).
torch::Tensor ConvRelu(torch::nn::Conv2d& conv, torch::nn::BatchNorm2d& bn, const torch::Tensor& x) {
  torch::Tensor y = conv(x);
  if (!bn.is_empty()) y = bn(y);
  return torch::relu_(y);
}

// conv <- conv followed by bn in eval mode: w' = w g / sqrt(v + eps), b' = (b - m) g / sqrt(v + eps) + beta; the
// holder is emptied, so ConvRelu skips it.
void FoldInto(torch::nn::Conv2d& conv, torch::nn::BatchNorm2d& bn) {
  if (bn.is_empty()) return;
  torch::NoGradGuard no_grad;
  const torch::Tensor scale = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());  // [Cout]
  conv->weight.mul_(scale.view({-1, 1, 1, 1}));
  conv->bias.sub_(bn->running_mean).mul_(scale).add_(bn->bias);
  bn = torch::nn::BatchNorm2d{nullptr};
}

std::string ShapeString(const torch::Tensor& t) {
  std::ostringstream ss;
  ss << t.sizes();
  return ss.str();
}

}  // namespace

void FeatureNetworkOptions::Check() const {
  if (stem_channels < 1 || stem_channels > 256) {
    throw std::invalid_argument("FeatureNetworkOptions::stem_channels = " + std::to_string(stem_channels) +
                                " must be in [1, 256]");
  }
}

torch::Tensor SampleUnitDescriptors(const torch::Tensor& map, const std::vector<float>& xy, int W, int H) {
  CheckShape(map, {1, -1, -1, -1}, "SampleUnitDescriptors map");
  if (xy.size() % 2 != 0 || W < 1 || H < 1)
    throw std::invalid_argument("SampleUnitDescriptors: xy must be [N, 2], W, H >= 1");
  const int64_t n = static_cast<int64_t>(xy.size() / 2);
  if (n == 0) return torch::zeros({0, map.size(1)}, map.options());
  auto grid = torch::from_blob(const_cast<float*>(xy.data()), {1, 1, n, 2}, torch::kFloat).clone();
  grid.select(3, 0).add_(0.5).div_(W).mul_(2).sub_(1);
  grid.select(3, 1).add_(0.5).div_(H).mul_(2).sub_(1);
  namespace F = torch::nn::functional;
  const auto d =
      F::grid_sample(map, grid.to(map.device()),
                     F::GridSampleFuncOptions().mode(torch::kBilinear).align_corners(false));  // [1, C, 1, N]
  return F::normalize(d.view({map.size(1), n}).t(), F::NormalizeFuncOptions().dim(1));         // [N, C]
}

void CheckShape(const torch::Tensor& t, const std::vector<int64_t>& sizes, const char* what) {
  bool ok = t.defined() && t.dim() == static_cast<int64_t>(sizes.size());
  for (size_t i = 0; ok && i < sizes.size(); ++i) ok = sizes[i] < 0 || t.size(i) == sizes[i];
  if (!ok) {
    std::ostringstream want;
    want << "[";
    for (size_t i = 0; i < sizes.size(); ++i)
      want << (i ? ", " : "") << (sizes[i] < 0 ? std::string("*") : std::to_string(sizes[i]));
    want << "]";
    throw std::invalid_argument(std::string(what) + ": expected shape " + want.str() + ", got " +
                                (t.defined() ? ShapeString(t) : "undefined"));
  }
}

EncoderImpl::EncoderImpl(const FeatureNetworkOptions& o) {
  o.Check();
  const int s = o.stem_channels;
  conv1a = register_module("conv1a", Conv(1, s, 3));
  conv1b = register_module("conv1b", Conv(s, s, 3));
  conv2a = register_module("conv2a", Conv(s, 64, 3));
  conv2b = register_module("conv2b", Conv(64, 64, 3));
  conv3a = register_module("conv3a", Conv(64, 128, 3));
  conv3b = register_module("conv3b", Conv(128, 128, 3));
  conv4a = register_module("conv4a", Conv(128, 256, 3));
  conv4b = register_module("conv4b", Conv(256, 256, 3));
  const bool bn = o.batch_norm;
  bn1a = MaybeBatchNorm(this, "bn1a", s, bn);
  bn1b = MaybeBatchNorm(this, "bn1b", s, bn);
  bn2a = MaybeBatchNorm(this, "bn2a", 64, bn);
  bn2b = MaybeBatchNorm(this, "bn2b", 64, bn);
  bn3a = MaybeBatchNorm(this, "bn3a", 128, bn);
  bn3b = MaybeBatchNorm(this, "bn3b", 128, bn);
  bn4a = MaybeBatchNorm(this, "bn4a", 256, bn);
  bn4b = MaybeBatchNorm(this, "bn4b", 256, bn);
}

void EncoderImpl::FoldBatchNormForInference() {
  FoldInto(conv1a, bn1a), FoldInto(conv1b, bn1b), FoldInto(conv2a, bn2a), FoldInto(conv2b, bn2b);
  FoldInto(conv3a, bn3a), FoldInto(conv3b, bn3b), FoldInto(conv4a, bn4a), FoldInto(conv4b, bn4b);
}

torch::Tensor EncoderImpl::features_8(const torch::Tensor& image) {
  namespace F = torch::nn::functional;
  return F::max_pool2d(Blocks(image, 4, 0, nullptr), F::MaxPool2dFuncOptions(2));  // [B,128,H/8,W/8]
}

torch::Tensor EncoderImpl::block_features(const torch::Tensor& image, int stride) {
  if (stride != 1 && stride != 2 && stride != 4) {
    throw std::invalid_argument("block_features: stride must be 1, 2 or 4, got " + std::to_string(stride));
  }
  return Blocks(image, stride, 0, nullptr);
}

torch::Tensor EncoderImpl::Blocks(const torch::Tensor& image, int last_stride, int capture_stride,
                                  torch::Tensor* captured, torch::Tensor* pooled_conv2) {
  CheckShape(image, {-1, 1, -1, -1}, "Encoder input");
  if (image.size(2) % 16 != 0 || image.size(3) % 16 != 0) {
    throw std::invalid_argument("Encoder input: H and W must be multiples of 16");
  }
  namespace F = torch::nn::functional;
  auto x = ConvRelu(conv1b, bn1b, ConvRelu(conv1a, bn1a, image));  // [B,s,H,W]
  if (capture_stride == 1) *captured = x;
  if (last_stride == 1) return x;
  x = F::max_pool2d(x, F::MaxPool2dFuncOptions(2));
  x = ConvRelu(conv2b, bn2b, ConvRelu(conv2a, bn2a, x));  // [B,64,H/2,W/2]
  if (capture_stride == 2) *captured = x;
  if (last_stride == 2) return x;
  x = F::max_pool2d(x, F::MaxPool2dFuncOptions(2));
  if (pooled_conv2 != nullptr) *pooled_conv2 = x;
  x = ConvRelu(conv3b, bn3b, ConvRelu(conv3a, bn3a, x));  // [B,128,H/4,W/4]
  if (capture_stride == 4) *captured = x;
  return x;
}

EncoderOutput EncoderImpl::forward(const torch::Tensor& image, int block_stride, bool keep_pooled_conv2) {
  if (block_stride != 0 && block_stride != 1 && block_stride != 2 && block_stride != 4) {
    throw std::invalid_argument("Encoder: block_stride must be 0, 1, 2 or 4, got " + std::to_string(block_stride));
  }
  namespace F = torch::nn::functional;
  EncoderOutput out;
  out.features_8 =
      F::max_pool2d(Blocks(image, 4, block_stride, &out.block, keep_pooled_conv2 ? &out.pooled_conv2 : nullptr),
                    F::MaxPool2dFuncOptions(2));
  const auto x = ConvRelu(conv4b, bn4b, ConvRelu(conv4a, bn4a, out.features_8));
  out.features_16 = F::max_pool2d(x, F::MaxPool2dFuncOptions(2));  // [B,256,H/16,W/16]
  return out;
}

KeypointDecoderImpl::KeypointDecoderImpl(bool batch_norm) {
  conv_a = register_module("conv_a", Conv(128, 256, 3));
  conv_b = register_module("conv_b", Conv(256, 65, 1));
  bn_a = MaybeBatchNorm(this, "bn_a", 256, batch_norm);
}

void KeypointDecoderImpl::FoldBatchNormForInference() { FoldInto(conv_a, bn_a); }

torch::Tensor KeypointDecoderImpl::forward(const torch::Tensor& features_8) {
  CheckShape(features_8, {-1, 128, -1, -1}, "KeypointDecoder input");
  return conv_b(ConvRelu(conv_a, bn_a, features_8));
}

KeypointBranchImpl::KeypointBranchImpl(bool batch_norm) {
  conv3a = register_module("conv3a", Conv(64, 128, 3));
  conv3b = register_module("conv3b", Conv(128, 128, 3));
  bn3a = MaybeBatchNorm(this, "bn3a", 128, batch_norm);
  bn3b = MaybeBatchNorm(this, "bn3b", 128, batch_norm);
}

void KeypointBranchImpl::FoldBatchNormForInference() { FoldInto(conv3a, bn3a), FoldInto(conv3b, bn3b); }

torch::Tensor KeypointBranchImpl::forward(const torch::Tensor& pooled_conv2) {
  CheckShape(pooled_conv2, {-1, 64, -1, -1}, "KeypointBranch input (conv2b pooled to 1/4)");
  const auto x = ConvRelu(conv3b, bn3b, ConvRelu(conv3a, bn3a, pooled_conv2));                  // [B,128,H/4,W/4]
  return torch::nn::functional::max_pool2d(x, torch::nn::functional::MaxPool2dFuncOptions(2));  // [B,128,H/8,W/8]
}

torch::Tensor KeypointLogitsToProbability(const torch::Tensor& logits) {
  CheckShape(logits, {-1, 65, -1, -1}, "keypoint logits");
  const auto prob = torch::softmax(logits, 1).slice(1, 0, 64);  // [B,64,h,w], dustbin dropped
  return torch::pixel_shuffle(prob, 8);                         // [B,1,8h,8w]
}

DescriptorDecoderImpl::DescriptorDecoderImpl(bool batch_norm) {
  conv_a = register_module("conv_a", Conv(256, 256, 3));
  conv_b = register_module("conv_b", Conv(256, 256, 1));
  bn_a = MaybeBatchNorm(this, "bn_a", 256, batch_norm);
}

void DescriptorDecoderImpl::FoldBatchNormForInference() { FoldInto(conv_a, bn_a); }

torch::Tensor DescriptorDecoderImpl::forward(const torch::Tensor& features_16) {
  CheckShape(features_16, {-1, 256, -1, -1}, "DescriptorDecoder input");
  const auto d = conv_b(ConvRelu(conv_a, bn_a, features_16));
  return torch::nn::functional::normalize(d, torch::nn::functional::NormalizeFuncOptions().dim(1));
}

FeatureNetworkImpl::FeatureNetworkImpl(const FeatureNetworkOptions& options) : options_(options) {
  encoder = register_module("encoder", Encoder(options));
  keypoint_decoder = register_module("keypoint_decoder", KeypointDecoder(options.batch_norm));
  descriptor_decoder = register_module("descriptor_decoder", DescriptorDecoder(options.batch_norm));
  if (options.keypoint_branch) {
    keypoint_branch = register_module("keypoint_branch", KeypointBranch(options.batch_norm));
  }
}

void FeatureNetworkImpl::FoldBatchNormForInference() {
  encoder->FoldBatchNormForInference();
  keypoint_decoder->FoldBatchNormForInference();
  descriptor_decoder->FoldBatchNormForInference();
  if (keypoint_branch) keypoint_branch->FoldBatchNormForInference();
}

void FeatureNetworkImpl::ToChannelsLastForInference() {
  torch::NoGradGuard no_grad;
  for (torch::Tensor& p : parameters()) {
    if (p.dim() == 4) p.set_data(p.contiguous(torch::MemoryFormat::ChannelsLast));
  }
}

FeatureNetworkOutput FeatureNetworkImpl::forward(const torch::Tensor& image, int dense_stride) {
  if (dense_stride != 0 && dense_stride != 1 && dense_stride != 2 && dense_stride != 4 && dense_stride != 8) {
    throw std::invalid_argument("FeatureNetwork: dense_stride must be 0, 1, 2, 4 or 8, got " +
                                std::to_string(dense_stride));
  }
  const EncoderOutput e =
      encoder(image, dense_stride == 8 ? 0 : dense_stride, /*keep_pooled_conv2=*/!keypoint_branch.is_empty());
  FeatureNetworkOutput out;
  out.dense = dense_stride == 8 ? e.features_8 : e.block;
  out.features_8 = e.features_8;
  out.features_16 = e.features_16;
  out.keypoint_logits = keypoint_decoder(keypoint_branch ? keypoint_branch(e.pooled_conv2) : e.features_8);
  out.descriptors = descriptor_decoder(e.features_16);
  return out;
}

torch::Tensor FeatureNetworkImpl::dense_features(const torch::Tensor& image, int stride) {
  if (stride != 1 && stride != 2 && stride != 4 && stride != 8) {
    throw std::invalid_argument("dense_features: stride must be 1, 2, 4 or 8, got " + std::to_string(stride));
  }
  if (stride == 8) return encoder->features_8(image);
  return encoder->block_features(image, stride);
}

torch::Tensor FeatureNetworkImpl::keypoint_logits(const torch::Tensor& image) {
  if (keypoint_branch) return keypoint_logits_of_pooled_conv2(PooledConv2(image));
  return keypoint_decoder(encoder->features_8(image));
}

torch::Tensor FeatureNetworkImpl::PooledConv2(const torch::Tensor& image) {
  return torch::nn::functional::max_pool2d(encoder->block_features(image, 2),
                                           torch::nn::functional::MaxPool2dFuncOptions(2));  // [B,64,H/4,W/4]
}

torch::Tensor FeatureNetworkImpl::keypoint_logits_of_features_8(const torch::Tensor& features_8) {
  CheckShape(features_8, {-1, kFineFeatureChannels, -1, -1}, "keypoint decoder input features_8");
  if (keypoint_branch) {
    throw std::invalid_argument(
        "keypoint_logits_of_features_8: this network's keypoint decoder reads its keypoint "
        "branch, not the encoder's features_8");
  }
  return keypoint_decoder(features_8);
}

torch::Tensor FeatureNetworkImpl::keypoint_logits_of_pooled_conv2(const torch::Tensor& pooled_conv2) {
  if (!keypoint_branch) {
    throw std::invalid_argument(
        "keypoint_logits_of_pooled_conv2: this network has no keypoint branch (its keypoint decoder reads the "
        "encoder's features_8)");
  }
  return keypoint_decoder(keypoint_branch(pooled_conv2));
}

torch::Tensor FeatureNetworkImpl::keypoint_logits_on_frozen_encoder(const torch::Tensor& image) {
  torch::Tensor below;  // features_8, or with a keypoint branch conv2b pooled
  {
    torch::NoGradGuard no_grad;
    below = keypoint_branch ? PooledConv2(image) : encoder->features_8(image);
  }
  return keypoint_branch ? keypoint_logits_of_pooled_conv2(below) : keypoint_decoder(below);
}

}  // namespace superncn
