#include "colmap_plugin/match_pipeline.h"

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "colmap_plugin/batched_transaction.h"
#include "colmap_plugin/database.h"
#include "colmap_plugin/pairs.h"
#include "colmap_plugin/progress.h"
#include "colmap_plugin/writer_lock.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Keypoints ToKeypoints(const ExtractedFeatures& f) { return Keypoints{2, f.keypoints}; }

}  // namespace

bool MatchPipelineOptions::Check() const {
  if (database_path.empty()) throw std::invalid_argument("--database_path is required");
  if (image_path.empty()) throw std::invalid_argument("--image_path is required");
  if (pairs_path.empty() && pairing != "exhaustive" && pairing != "sequential") {
    throw std::invalid_argument("--pairing '" + pairing + "' is not one of exhaustive, sequential");
  }
  if (sequential_overlap < 1) throw std::invalid_argument("--sequential_overlap must be >= 1");
  if (reconstruct && output_path.empty()) throw std::invalid_argument("--reconstruct needs --output_path");
  if (reconstruct && skip_verification) throw std::invalid_argument("--reconstruct needs verification");
  if (image_batch_size < 1 || pair_batch_size < 1) throw std::invalid_argument("batch sizes must be >= 1");
  matcher.Check();
  camera.Check();
  verification.Check();
  if (colmap_threads != -1 && colmap_threads < 1) throw std::invalid_argument("--colmap_threads must be -1 or >= 1");
  if (verification.num_threads != VerificationOptions{}.num_threads) {  // it would be silently replaced
    throw std::invalid_argument("MatchPipelineOptions: set colmap_threads, not verification.num_threads");
  }
  return true;
}

std::string MatchPipelineSummary::ToString() const {
  std::ostringstream ss;
  ss << "SuperNCN match summary (model: " << model << ")\n"
     << "  images:            " << num_images << " (" << images_added << " added, " << images_extracted
     << " encoded)\n"
     << "  pairs:             " << num_pairs << " (" << pairs_matched << " matched, " << pairs_skipped
     << " already in the database)\n"
     << "  matches per pair:  " << (pairs_matched ? static_cast<double>(num_matches) / pairs_matched : 0.0) << "\n"
     << "  verified pairs:    " << pairs_verified << "\n"
     << "  time per stage:    decode " << seconds_decode << " s, encoder " << seconds_encoder << " s, NC "
     << seconds_nc << " s, merge " << seconds_merge << " s, database " << seconds_write << " s, verification "
     << seconds_verify << " s, mapper " << seconds_map << " s\n";
  if (reconstruction) ss << reconstruction->ToString();
  return ss.str();
}

MatchPipelineSummary RunMatchPipeline(const MatchPipelineOptions& o) {
  o.Check();
  MatchPipelineSummary summary;

  // ---- 1. Check everything before the first write.
  const std::vector<std::string> names =
      o.image_list_path.empty() ? ListImageNames(o.image_path) : ReadImageList(o.image_list_path);
  if (names.size() < 2) throw std::invalid_argument(o.image_path + ": need at least 2 images, found " + std::to_string(names.size()));
  std::vector<ImageFileInfo> files;
  for (const auto& name : names) files.push_back(ReadImageFileInfo(o.image_path, name));
  const ImagePairNames pairs = !o.pairs_path.empty()      ? ReadPairsFile(o.pairs_path, names)
                               : o.pairing == "sequential" ? SequentialPairs(names, o.sequential_overlap)
                                                           : ExhaustivePairs(names);
  const std::optional<ColmapRunner> colmap =
      CheckBeforeFirstWrite(o.database_path, names, !o.skip_verification, o.colmap_path);
  const std::string weights = o.weights.empty() ? DefaultWeightsPath() : o.weights;
  SuperNCNMatcher matcher(o.matcher, weights, o.allow_untrained);
  summary.model = matcher.ModelDescription();
  summary.num_images = static_cast<int>(names.size());
  summary.num_pairs = static_cast<int>(pairs.size());

  std::optional<Database> existing;
  if (fs::exists(o.database_path)) existing.emplace(Database::Open(o.database_path, Database::Mode::kReadWrite));
  const ImagePlan plan = PlanImages(existing ? &*existing : nullptr, o.camera, files);
  std::map<std::string, image_t> existing_ids;
  std::set<std::string> has_keypoints;
  for (const auto& p : plan.images) {
    if (p.existing_image_id < 0) continue;
    existing_ids[p.file.name] = p.existing_image_id;
    if (existing->ExistsKeypoints(p.existing_image_id)) has_keypoints.insert(p.file.name);
  }
  // Pairs already matched are kept (a rerun), unless --overwrite.
  std::vector<bool> pending(pairs.size(), true);
  std::set<std::string> needed;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto& [a, b] = pairs[i];
    if (!o.overwrite && existing_ids.count(a) && existing_ids.count(b) &&
        existing->ExistsMatches(existing_ids[a], existing_ids[b])) {
      pending[i] = false;
      ++summary.pairs_skipped;
      continue;
    }
    needed.insert(a);
    needed.insert(b);
  }
  for (const auto& name : names) {
    if (!has_keypoints.count(name)) needed.insert(name);
  }

  // ---- 2. Encode each needed image once, holding the one-writer lock from here to the end of the run.
  const DatabaseWriterLock writer_lock(o.database_path);
  std::map<std::string, ExtractedFeatures> features;
  {
    ProgressLine progress("encoding images", static_cast<int>(needed.size()));
    int done = 0;
    for (const auto& file : files) {
      if (!needed.count(file.name)) continue;
      auto t0 = std::chrono::steady_clock::now();
      const cv::Mat gray = cv::imread(file.path, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
      if (gray.empty()) throw std::invalid_argument(file.path + ": cannot decode image");
      summary.seconds_decode += SecondsSince(t0);
      features[file.name] = matcher.Extract(gray);
      progress.Update(++done);
    }
    if (done > 0) progress.Finish();
    summary.images_extracted = done;
  }
  // Stored keypoints must be the ones this model makes, or matches would index the wrong points.
  std::set<std::string> replace_keypoints;
  for (const auto& name : has_keypoints) {
    if (!features.count(name)) continue;
    const Keypoints stored = existing->ReadKeypoints(existing_ids[name]);
    if (stored.cols == 2 && stored.data == features[name].keypoints) continue;
    if (!o.overwrite) {
      throw DatabaseError(o.database_path + ": image '" + name + "' already has " + std::to_string(stored.rows()) +
                          " keypoints that differ from this model's " +
                          std::to_string(features[name].num_keypoints()) +
                          " (another tool or --max_image_size); pass --overwrite to replace them and their matches");
    }
    replace_keypoints.insert(name);
  }

  // ---- 3. Write images (cameras, image rows, keypoints) in batches.
  auto t0 = std::chrono::steady_clock::now();
  Database db = existing ? std::move(*existing) : Database::Create(o.database_path);
  const std::map<std::string, image_t> ids = WritePlannedImagesInBatches(
      &db, plan, o.image_batch_size,
      [&](size_t i, image_t id) {
        const std::string& name = plan.images[i].file.name;
        if (replace_keypoints.count(name)) db.DeleteFeaturesAndMatchesOfImage(id);
        if (!has_keypoints.count(name) || replace_keypoints.count(name)) db.WriteKeypoints(id, ToKeypoints(features.at(name)));
      },
      &summary.images_added);
  summary.seconds_write += SecondsSince(t0);

  // ---- 4. Match the pending pairs, committing every pair_batch_size pairs.
  {
    const int num_pending = static_cast<int>(std::count(pending.begin(), pending.end(), true));
    ProgressLine progress("matching pairs", num_pending);
    BatchedTransaction batch(&db, o.pair_batch_size);
    int done = 0;
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!pending[i]) continue;
      const auto& [a, b] = pairs[i];
      const MatchedKeypoints m = matcher.Match(features.at(a), features.at(b));
      FeatureMatches matches;
      matches.reserve(m.matches.size());
      for (const auto& [ia, ib] : m.matches) matches.push_back({ia, ib});
      t0 = std::chrono::steady_clock::now();
      const image_t id_a = ids.at(a), id_b = ids.at(b);
      if (o.overwrite && db.ExistsMatches(id_a, id_b)) db.DeleteMatchesAndGeometry(id_a, id_b);
      db.WriteMatches(id_a, id_b, matches);
      batch.Step();
      summary.seconds_write += SecondsSince(t0);
      summary.num_matches += matches.size();
      ++summary.pairs_matched;
      progress.Update(++done);
    }
    t0 = std::chrono::steady_clock::now();
    batch.Finish();
    summary.seconds_write += SecondsSince(t0);
    if (done > 0) progress.Finish();
  }
  const StageTimes& st = matcher.stage_times();
  summary.seconds_decode += st.resize;
  summary.seconds_encoder = st.encoder;
  summary.seconds_nc = st.nc;
  summary.seconds_merge = st.merge;

  // ---- 5. COLMAP verification of exactly these pairs, then the mapper.
  if (!o.skip_verification) {
    t0 = std::chrono::steady_clock::now();
    VerificationOptions verification = o.verification;
    verification.num_threads = o.colmap_threads;
    summary.pairs_verified = VerifyPairs(*colmap, o.database_path, pairs, verification);
    summary.seconds_verify = SecondsSince(t0);
    if (o.reconstruct) {
      t0 = std::chrono::steady_clock::now();
      MapperOptions mapper = MapperOptions::ForIntrinsics(!o.camera.camera_params.empty());
      mapper.num_threads = o.colmap_threads;
      summary.reconstruction = colmap->Map(o.database_path, o.image_path, o.output_path, mapper);
      summary.seconds_map = SecondsSince(t0);
    }
  }
  return summary;
}

}  // namespace superncn
