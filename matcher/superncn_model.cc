#include "matcher/superncn_model.h"

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace superncn {
namespace {

constexpr int kFormatVersion = 1;
constexpr const char* kFormatName = "superncn-checkpoint";

std::string Shape(const torch::Tensor& t) {
  std::ostringstream ss;
  ss << t.sizes();
  return ss.str();
}

}  // namespace

void ModelArchitecture::Check() const {
  features.Check();
  nc.Check();
}

SuperNCNModelImpl::SuperNCNModelImpl(const ModelArchitecture& architecture) : architecture_(architecture) {
  architecture.Check();
  features = register_module("features", FeatureNetwork(architecture.features));
  nc = register_module("nc", NeighbourhoodConsensus(architecture.nc));
}

void SaveCheckpoint(const std::string& path, SuperNCNModel& model, const ModelProvenance& p, bool trained) {
  const ModelArchitecture& a = model->architecture();
  nlohmann::json meta = {
      {"format", kFormatName},
      {"format_version", kFormatVersion},
      {"trained", trained},
      {"architecture",
       {{"stem_channels", a.features.stem_channels},
        {"batch_norm", a.features.batch_norm},
        {"nc_kernel_sizes", a.nc.kernel_sizes},
        {"nc_channels", a.nc.channels},
        {"nc_symmetric", a.nc.symmetric}}},
      {"provenance", {{"command", p.command}, {"data", p.data}, {"commit", p.commit}, {"notes", p.notes}}}};
  // Written only when on, so the files of networks without one keep their metadata.
  if (a.features.keypoint_branch) meta["architecture"]["keypoint_branch"] = true;
  torch::serialize::OutputArchive archive;
  archive.write("metadata", c10::IValue(meta.dump()));
  torch::NoGradGuard no_grad;
  for (const auto& item : model->named_parameters()) archive.write(item.key(), item.value().detach().cpu());
  for (const auto& item : model->named_buffers()) archive.write(item.key(), item.value().detach().cpu(), true);
  const std::string tmp = path + ".tmp";
  archive.save_to(tmp);
  std::filesystem::rename(tmp, path);  // a crash never leaves half a checkpoint under the real name
}

LoadedModel LoadCheckpoint(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw CheckpointError(path + ": weights file does not exist");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw CheckpointError(path + ": not a SuperNCN checkpoint (cannot read the archive: " +
                          std::string(e.what_without_backtrace()).substr(0, 200) + ")");
  }
  c10::IValue meta_value;
  if (!archive.try_read("metadata", meta_value) || !meta_value.isString()) {
    throw CheckpointError(path + ": no 'metadata' entry (not a SuperNCN checkpoint)");
  }
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(meta_value.toStringRef());
    if (meta.at("format") != kFormatName) throw CheckpointError(path + ": metadata format is not " + kFormatName);
    if (meta.at("format_version").get<int>() > kFormatVersion) {
      throw CheckpointError(path + ": checkpoint format version " + meta.at("format_version").dump() +
                            " is newer than this build reads (" + std::to_string(kFormatVersion) + ")");
    }
  } catch (const nlohmann::json::exception& e) {
    throw CheckpointError(path + ": malformed metadata: " + e.what());
  }
  ModelArchitecture a;
  LoadedModel loaded;
  try {
    const auto& arch = meta.at("architecture");
    a.features.stem_channels = arch.at("stem_channels").get<int>();
    a.features.batch_norm = arch.value("batch_norm", false);  // absent in checkpoints from before v7
    a.features.keypoint_branch = arch.value("keypoint_branch", false);
    a.nc.kernel_sizes = arch.at("nc_kernel_sizes").get<std::vector<int>>();
    a.nc.channels = arch.at("nc_channels").get<std::vector<int>>();
    a.nc.symmetric = arch.at("nc_symmetric").get<bool>();
    const auto& prov = meta.at("provenance");
    loaded.provenance = {prov.value("command", ""), prov.value("data", ""), prov.value("commit", ""),
                         prov.value("notes", "")};
    loaded.trained = meta.value("trained", false);
  } catch (const nlohmann::json::exception& e) {
    throw CheckpointError(path + ": malformed architecture in metadata: " + e.what());
  }
  try {
    a.Check();
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(path + ": invalid architecture: " + e.what());
  }
  loaded.model = SuperNCNModel(a);
  torch::NoGradGuard no_grad;
  std::vector<std::string> problems;
  std::set<std::string> expected;
  // Parameters, then buffers (BatchNorm's running statistics): every one must be in the file with its shape.
  auto read_all = [&](torch::OrderedDict<std::string, torch::Tensor> tensors, bool buffers) {
    for (auto& item : tensors) {
      expected.insert(item.key());
      torch::Tensor t;
      if (!archive.try_read(item.key(), t, buffers)) {
        problems.push_back("missing tensor '" + item.key() + "'");
        continue;
      }
      if (t.sizes() != item.value().sizes()) {
        problems.push_back("tensor '" + item.key() + "' has shape " + Shape(t) + ", the architecture needs " +
                           Shape(item.value()));
        continue;
      }
      item.value().copy_(t);
    }
  };
  read_all(loaded.model->named_parameters(), false);
  read_all(loaded.model->named_buffers(), true);
  for (const auto& key : archive.keys()) {
    if (key != "metadata" && !expected.count(key)) problems.push_back("unexpected tensor '" + key + "'");
  }
  if (!problems.empty()) {
    std::string msg = path + ": weights do not fit the architecture in its metadata:";
    for (size_t i = 0; i < problems.size() && i < 5; ++i) msg += "\n  " + problems[i];
    if (problems.size() > 5) msg += "\n  ... and " + std::to_string(problems.size() - 5) + " more";
    throw CheckpointError(msg);
  }
  return loaded;
}

}  // namespace superncn
