#include "colmap_plugin/match_pipeline.h"

#include <chrono>
#include <filesystem>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include "colmap_db/database.h"
#include "colmap_db/image_integrity.h"
#include "colmap_db/pairs.h"
#include "colmap_db/writer_lock.h"
#include "colmap_plugin/feature_adjustment.h"
#include "colmap_plugin/feature_files.h"
#include "formats/hloc_h5_format.h"
#include "formats/import_data.h"
#include "formats/shards.h"
#include "matcher/global_descriptor.h"
#include "util/image_files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/timer.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

std::string BesideDatabase(const std::string& database_path, const std::string& suffix) {
  return fs::path(database_path).replace_extension(suffix).string();
}

// What every stage works on: the images and pairs of the run.
struct RunInputs {
  std::vector<std::string> names;
  std::vector<ImageFileInfo> files;
  std::vector<std::string> mask_files;  // per image, "" when it has no mask
  bool masked = false;                  // --mask_path given
  ImagePairNames pairs;
};

// Each image's mask file (<mask_path>/<name>.png, as COLMAP), checked to decode at the image's size.
std::vector<std::string> MaskFilesOf(const std::string& mask_path, const std::vector<ImageFileInfo>& files) {
  std::vector<std::string> masks(files.size());
  if (mask_path.empty()) return masks;
  if (!fs::is_directory(mask_path)) throw std::invalid_argument(mask_path + ": --mask_path is not a folder");
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string path = (fs::path(mask_path) / (files[i].name + ".png")).string();
    if (!fs::exists(path)) continue;
    const cv::Mat mask = DecodeCheckedImage(path, ImageColour::kGray);
    if (mask.cols != files[i].width || mask.rows != files[i].height) {
      throw std::invalid_argument(path + ": mask is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                                  ", its image " + std::to_string(files[i].width) + "x" +
                                  std::to_string(files[i].height));
    }
    masks[i] = path;
  }
  return masks;
}

// The pipeline's options that change the keypoints, for the files' stamps.
std::string PipelineStamp(const MatchPipelineOptions& o) {
  std::string stamp = "apply_exif_orientation=" + std::to_string(o.apply_exif_orientation) + "\n";
  if (!o.mask_path.empty()) stamp += "mask_path=" + fs::weakly_canonical(fs::absolute(o.mask_path)).string() + "\n";
  return stamp;
}

// hloc's pair key writes '/' in names as '-', so "sub/x.jpg" and "sub-x.jpg" would share their pairs' entries in the
// matches file: refused before the first write, naming both.
void RefuseHlocKeyCollisions(const std::vector<std::string>& names) {
  std::map<std::string, std::string> owner;
  for (const auto& name : names) {
    const std::string key = HlocKeyName(name);
    const auto [it, fresh] = owner.emplace(key, name);
    if (!fresh) {
      throw std::invalid_argument("images '" + it->second + "' and '" + name + "' share hloc's pair key '" + key +
                                  "' (it writes '/' in names as '-'); rename one of them");
    }
  }
}

RunInputs ReadRunInputs(const MatchPipelineOptions& o) {
  RunInputs in;
  const ImportOptions& db = o.import;
  const bool listed = !db.image_list_path.empty() || !db.image_names.empty();
  in.names = listed ? ListedImages(db) : ListImageNames(db.image_path);
  RefuseHlocKeyCollisions(in.names);
  if (in.names.size() < 2) {
    throw std::invalid_argument(db.image_path + ": need at least 2 images, found " + std::to_string(in.names.size()));
  }
  for (const auto& name : in.names) in.files.push_back(ReadImageFileInfo(db.image_path, name));
  in.mask_files = MaskFilesOf(o.mask_path, in.files);
  in.masked = !o.mask_path.empty();
  if (!o.apply_exif_orientation) {
    for (auto& f : in.files) f.exif_orientation = 1;
  }
  if (!o.pairs_path.empty()) {
    in.pairs = ReadPairsFile(o.pairs_path, in.names);
  } else if (o.pairs) {
    in.pairs = CheckPairList(*o.pairs, in.names);
  } else if (o.pairing == ImagePairing::kSequential) {
    in.pairs = SequentialPairs(in.names, o.sequential_overlap);
  } else if (o.pairing == ImagePairing::kExhaustive) {
    in.pairs = ExhaustivePairs(in.names);
  }  // retrieval: once the features are extracted (RetrievalPairsOf)
  return in;
}

// The importer's options for this run's files, images and pairs.
ImportOptions ImportOptionsOf(const MatchPipelineOptions& o, const RunInputs* in) {
  ImportOptions io = o.import;
  io.format = ImportFormat::kHlocH5;
  io.features_path = o.refinement.enabled ? o.RefinedFeaturesPath() : o.FeaturesPath();
  io.matches_path = o.MatchesPath();
  io.import_descriptors = false;  // COLMAP needs none; the features file keeps them
  io.with_shards = true;
  if (in) {
    io.image_names = in->names;
    io.pairs = in->pairs;
  }
  return io;
}

// The features files of a run (the unsharded one and every shard file), read-only: where each image's features are.
// An extraction shard leaves out the files of the shards running beside it (FilesWithShardsExceptSiblings).
class FeatureFileSet {
 public:
  FeatureFileSet(const std::string& path, const FileStamp& stamp, const Shard& extracting = {}) : path_(path) {
    for (const auto& file : FilesWithShardsExceptSiblings(path, extracting)) {
      files_.emplace_back(file, stamp, /*writable=*/false);
    }
  }
  // The first file that holds the image, or nullptr.
  const FeaturesFile* Find(const std::string& name) const {
    for (const auto& f : files_) {
      if (f.Contains(name)) return &f;
    }
    return nullptr;
  }
  // As Find, but an image without features throws InputFileError naming the file and `hint` (what to do).
  const FeaturesFile& Require(const std::string& name, const std::string& hint) const {
    const FeaturesFile* file = Find(name);
    if (!file) {
      throw InputFileError(path_ + ": no features for image '" + name + "' in it or its shard files (" + hint + ")");
    }
    return *file;
  }

 private:
  std::string path_;
  std::vector<FeaturesFile> files_;
};

// Whether any of `files` holds the pair's matches.
bool AnyHoldsPair(const std::vector<MatchesFile>& files, const std::string& a, const std::string& b) {
  for (const auto& f : files) {
    if (f.Contains(a, b)) return true;
  }
  return false;
}

// Throws InputFileError naming the matches file unless it or its shards hold every pair. Opening each file writable
// drops an entry a killed stage left unfinished, which the importer's reader would refuse; the locks refuse files
// that a stage is still writing. A refine shard opens them read-only: its siblings read them at the same time.
void RequireEveryPairMatched(const std::string& matches_path, const FileStamp& stamp, const ImagePairNames& pairs,
                             bool writable = true) {
  std::vector<MatchesFile> matches;
  for (const auto& path : FilesWithShards(matches_path)) {
    std::optional<DatabaseWriterLock> lock;
    if (writable) lock.emplace(path);
    matches.emplace_back(path, stamp, writable);
  }
  for (const auto& [a, b] : pairs) {
    if (!AnyHoldsPair(matches, a, b)) {
      throw InputFileError(matches_path + ": no matches for pair '" + a + "' '" + b +
                           "' in it or its shard files (run --stage match first)");
    }
  }
}

// What the features file records of image i's mask: its bytes' fingerprint, "none" for an image without a mask file
// under --mask_path, "" without --mask_path (the file's stamp already says there are no masks).
std::string MaskFingerprintOf(const RunInputs& in, size_t i) {
  if (!in.masked) return "";
  return in.mask_files[i].empty() ? "none" : FileFingerprint(in.mask_files[i]);
}

// The keypoints of an image were picked from it under its mask, and the files' stamps name only the mask folder: an
// image of another size or a mask file changed, added or removed since would leave its keypoints stale, so the run
// is refused before the first write.
void RefuseStaleEntries(const RunInputs& in, const FeatureFileSet& files) {
  for (size_t i = 0; i < in.names.size(); ++i) {
    const FeaturesFile* file = files.Find(in.names[i]);
    if (!file) continue;
    // An entry of another image of the same name (replaced, or another folder) is refused as well.
    const FeaturesFile::Origin origin = file->ReadOrigin(in.names[i]);
    if (origin.width != in.files[i].width || origin.height != in.files[i].height) {
      throw InputFileError(file->path() + ":/" + in.names[i] + ": extracted from a " + std::to_string(origin.width) +
                           "x" + std::to_string(origin.height) + " image, but " + in.files[i].path + " is " +
                           std::to_string(in.files[i].width) + "x" + std::to_string(in.files[i].height) +
                           "; pass another --features_path (or delete the file) to extract it again");
    }
    if (in.masked && !origin.mask.empty() && origin.mask != MaskFingerprintOf(in, i)) {
      throw InputFileError(file->path() + ":/" + in.names[i] + ": its mask (" +
                           (in.mask_files[i].empty() ? "now none" : in.mask_files[i]) +
                           ") changed since its keypoints were extracted; pass another --features_path (or delete the "
                           "file) to extract them again");
    }
  }
}

// The extract and match stages' workers: with one, the run's matcher on the calling thread; with more, each its own
// matcher, built on its worker's thread (libtorch's thread count is the thread's) with its share of the threads.
class StageWorkers {
 public:
  StageWorkers(SuperNCNMatcher& run_matcher, const MatchPipelineOptions& o, const std::string& weights)
      : run_matcher_(run_matcher), options_(o.matcher), weights_(weights), allow_untrained_(o.allow_untrained) {
    matchers_.resize(static_cast<size_t>(o.workers));
    options_.num_threads = std::max(1, ResolveThreads(o.matcher.num_threads) / o.workers);
  }
  int count() const { return static_cast<int>(matchers_.size()); }
  // On worker `worker`'s thread, before its first item.
  SuperNCNMatcher& Start(int worker) {
    if (count() == 1) return run_matcher_;
    matchers_[worker] = std::make_unique<SuperNCNMatcher>(options_, weights_, allow_untrained_);
    return *matchers_[worker];
  }
  // The stage times of the workers' own matchers (the run matcher keeps its own), once they have stopped.
  StageTimes Times() const {
    StageTimes t;
    for (const auto& m : matchers_) {
      if (m) t.Add(m->stage_times());
    }
    return t;
  }

 private:
  SuperNCNMatcher& run_matcher_;
  SuperNCNMatcherOptions options_;
  std::string weights_;
  bool allow_untrained_;
  std::vector<std::unique_ptr<SuperNCNMatcher>> matchers_;
};

// Items a stage's workers may compute ahead of the writer.
int64_t ItemsAhead(const StageWorkers& workers) { return 2 * int64_t{workers.count()}; }

// An image's features file entry as its worker computed it.
struct ExtractedEntry {
  FeatureArrays features;
  KeypointFeatures keypoint_features;
  KeypointPatches patches;
  double seconds_decode = 0;
};

// Extracts the shard's images that no file holds. With refinement each entry also stores the encoder's dense
// features at its stride sampled at its keypoints, from the same pass, so that the refine stage needs no map of an
// image for its tracks' references, and (store_patches) their windows, so that it needs no map at all.
void ExtractImages(StageWorkers& workers, const RunInputs& in, const Shard& shard, const FeatureFileSet& done,
                   const KeypointAdjustmentOptions& refinement, FeaturesFile& file, MatchPipelineSummary* s) {
  const int refinement_stride = refinement.enabled ? refinement.feature_stride : 0;
  std::vector<size_t> todo;
  for (size_t i = 0; i < in.files.size(); ++i) {
    if (!shard.Contains(i)) continue;
    if (done.Find(in.files[i].name)) {  // `done` includes this run's own file
      ++s->images_in_file;
    } else {
      todo.push_back(i);
    }
  }
  ProgressLine progress("extracting images", static_cast<int>(todo.size()));
  const auto make_extractor = [&](int worker) -> std::function<ExtractedEntry(int64_t)> {
    SuperNCNMatcher& matcher = workers.Start(worker);
    return [&in, &todo, &matcher, &refinement, refinement_stride](int64_t item) {
      const size_t i = todo[item];
      const ImageFileInfo& f = in.files[i];
      ExtractedEntry e;
      const auto t0 = Clock::now();
      const cv::Mat gray = DecodeImage(f.path, ImageColour::kGray);
      e.seconds_decode = SecondsSince(t0);
      DenseFeatures dense;
      e.features = SuperNCNMatcher::ToArrays(matcher.Extract(gray, f.exif_orientation, refinement_stride, &dense));
      if (!in.mask_files[i].empty()) {
        e.features = KeepKeypointsInMask(std::move(e.features), DecodeImage(in.mask_files[i], ImageColour::kGray),
                                         in.mask_files[i]);
      }
      if (refinement_stride > 0) {
        RefinementSamples samples = RefinementSamplesOf(std::move(dense), e.features, refinement);
        e.keypoint_features = std::move(samples.keypoint_features);
        e.patches = std::move(samples.patches);
      }
      return e;
    };
  };
  // The writes (each entry's flush waits on the disk) on a thread of their own, while the next image computes.
  BackgroundQueue writes(/*max_pending=*/1);
  ProduceInOrder<ExtractedEntry>(
      static_cast<int64_t>(todo.size()), workers.count(), ItemsAhead(workers), make_extractor,
      [&](int64_t item, ExtractedEntry&& e) {
        s->seconds_decode += e.seconds_decode;
        writes.Submit([&, i = todo[item], entry = std::make_shared<ExtractedEntry>(std::move(e))] {
          const auto t0 = Clock::now();
          file.Write(in.files[i].name, entry->features, MaskFingerprintOf(in, i), entry->keypoint_features,
                     entry->patches);
          s->seconds_write += SecondsSince(t0);
          progress.Update(++s->images_extracted);
        });
      });
  writes.Finish();
  if (!todo.empty()) progress.Finish();
}

bool UsesRetrieval(const MatchPipelineOptions& o) {
  return o.pairs_path.empty() && !o.pairs && o.pairing == ImagePairing::kRetrieval;
}

// Retrieval pairs from the extracted features: a deterministic function of the features, so every stage and shard
// computes the same pairs.
ImagePairNames RetrievalPairsOf(const MatchPipelineOptions& o, const std::vector<std::string>& names,
                                const FeatureFileSet& features) {
  const GlobalPooling pooling = o.retrieval_pooling;
  std::vector<float> descriptors;
  int dim = 0;
  for (const auto& name : names) {
    const FeaturesFile& file = features.Require(name, "retrieval pairs need every image extracted");
    std::vector<int> dims;
    const std::vector<float> map = file.ReadDescriptorMap(name, &dims);
    const std::vector<float> g = GlobalDescriptor(map, dims[0], dims[1], dims[2], pooling);
    if (dim != 0 && static_cast<int>(g.size()) != dim) throw InputFileError(file.path() + ": descriptor sizes differ");
    dim = static_cast<int>(g.size());
    descriptors.insert(descriptors.end(), g.begin(), g.end());
  }
  const auto neighbours = NearestNeighbours(descriptors, static_cast<int>(names.size()), dim, o.num_neighbours);
  return RetrievalPairs(names, neighbours, o.retrieval_sequential_overlap);
}

// The features of the images the match stage works on, read on demand; the least recently used leave first.
class FeatureCache {
 public:
  // file_mutex: held for each read (the writer's file access holds it too).
  FeatureCache(const FeatureFileSet& files, const SuperNCNMatcher& matcher, int capacity, std::mutex* file_mutex)
      : files_(files), matcher_(matcher), capacity_(capacity), file_mutex_(file_mutex) {}
  const ExtractedFeatures& Get(const std::string& name) {
    auto it = entries_.find(name);
    if (it != entries_.end()) {
      order_.splice(order_.begin(), order_, it->second.position);
      return it->second.features;
    }
    if (static_cast<int>(entries_.size()) >= capacity_) {
      entries_.erase(order_.back());
      order_.pop_back();
    }
    const auto t0 = Clock::now();
    order_.push_front(name);
    Entry& e = entries_[name];
    const FeaturesFile& file = files_.Require(name, "run --stage extract first");
    try {
      FeatureArrays arrays;
      {
        const std::lock_guard<std::mutex> lock(*file_mutex_);
        arrays = file.Read(name);
      }
      e.features = matcher_.FromArrays(std::move(arrays));
    } catch (const std::invalid_argument& error) {  // a shape this model cannot take: damage, named by its place
      entries_.erase(name);
      order_.pop_front();
      throw InputFileError(file.path() + ":/" + name + ": " + error.what());
    }
    e.position = order_.begin();
    seconds_read_ += SecondsSince(t0);
    return e.features;
  }
  double seconds_read() const { return seconds_read_; }

 private:
  struct Entry {
    ExtractedFeatures features;
    std::list<std::string>::iterator position;
  };
  const FeatureFileSet& files_;
  const SuperNCNMatcher& matcher_;
  int capacity_;
  std::mutex* file_mutex_;
  std::list<std::string> order_;  // most recent first
  std::map<std::string, Entry> entries_;
  double seconds_read_ = 0;
};

// A pair's matches as its worker computed them.
struct MatchedPair {
  int num_keypoints_a = 0;
  MatchedKeypoints matches;
};

void MatchPairs(StageWorkers& workers, const RunInputs& in, const Shard& shard, const FeatureFileSet& features,
                const std::vector<MatchesFile>& done, MatchesFile& file, int cache_size, MatchPipelineSummary* s) {
  ImagePairNames todo;
  for (size_t i = 0; i < in.pairs.size(); ++i) {
    if (!shard.Contains(i)) continue;
    const auto& [a, b] = in.pairs[i];
    if (file.Contains(a, b) || AnyHoldsPair(done, a, b)) {
      ++s->pairs_in_file;
    } else {
      todo.push_back(in.pairs[i]);
    }
  }
  std::mutex file_mutex;  // the stage files' readers (the workers' caches) and their writer, one at a time
  std::vector<std::unique_ptr<FeatureCache>> caches(static_cast<size_t>(workers.count()));
  ProgressLine progress("matching pairs", static_cast<int>(todo.size()));
  const auto make_matcher = [&](int worker) -> std::function<MatchedPair(int64_t)> {
    SuperNCNMatcher& matcher = workers.Start(worker);
    caches[worker] = std::make_unique<FeatureCache>(features, matcher, cache_size, &file_mutex);
    FeatureCache& cache = *caches[worker];
    return [&todo, &matcher, &cache](int64_t item) {
      const auto& [a, b] = todo[item];
      const ExtractedFeatures& fa = cache.Get(a);
      const ExtractedFeatures& fb = cache.Get(b);
      return MatchedPair{fa.num_keypoints(), matcher.Match(fa, fb)};
    };
  };
  ProduceInOrder<MatchedPair>(static_cast<int64_t>(todo.size()), workers.count(), ItemsAhead(workers), make_matcher,
                              [&](int64_t item, MatchedPair&& m) {
                                const auto& [a, b] = todo[item];
                                const auto t0 = Clock::now();
                                {
                                  const std::lock_guard<std::mutex> lock(file_mutex);
                                  file.Write(a, b, m.num_keypoints_a, m.matches);
                                }
                                s->seconds_write += SecondsSince(t0);
                                s->num_matches += m.matches.matches.size();
                                progress.Update(++s->pairs_matched);
                              });
  if (!todo.empty()) progress.Finish();
  for (const auto& cache : caches) {
    if (cache) s->seconds_read += cache->seconds_read();
  }
}

// The refined file's stamp: the features' and matches' stamps and the refinement's options.
FileStamp RefinedStamp(const FileStamp& features, const FileStamp& matches, const MatchPipelineOptions& o) {
  return {features.model, features.options + matches.options + o.refinement.Stamp()};
}

// Refines the tracked keypoints of the shard's images over the run's pairs (tracks and references from all of them,
// so that the shards give one process's result) and writes those that no refined file holds into `file`. The
// images in the refined files (`done`: an earlier run's, whose keypoints a database may hold) keep their refined
// keypoints and anchor the tracks they are in, so adding images or pairs later refines only the new images.
void RefineImages(SuperNCNMatcher& matcher, const MatchPipelineOptions& o, const RunInputs& in, const Shard& shard,
                  const FeatureFileSet& features, const std::string& features_path, const std::string& matches_path,
                  const FeatureFileSet& done, FeaturesFile& file, MatchPipelineSummary* s) {
  bool all_done = true;
  for (size_t i = 0; i < in.names.size(); ++i) all_done = all_done && (!shard.Contains(i) || done.Find(in.names[i]));
  if (all_done) return;
  const auto t0 = Clock::now();
  // The matches of exactly the run's pairs, by the importer's reader (no descriptors).
  const ImportData data = ReadHlocH5(FilesWithShards(features_path), FilesWithShards(matches_path), false);
  std::map<std::string, int> index;
  for (size_t i = 0; i < in.names.size(); ++i) index[in.names[i]] = static_cast<int>(i);
  std::set<std::pair<std::string, std::string>> run_pairs;
  for (const auto& [a, b] : in.pairs) run_pairs.insert(a < b ? std::make_pair(a, b) : std::make_pair(b, a));
  std::vector<PairKeypointMatches> pairs;
  for (const PairMatches& p : data.pairs) {
    const auto key = p.name1 < p.name2 ? std::make_pair(p.name1, p.name2) : std::make_pair(p.name2, p.name1);
    if (!run_pairs.count(key) || !index.count(p.name1) || !index.count(p.name2)) continue;
    PairKeypointMatches m{index[p.name1], index[p.name2], {}};
    for (const auto& fm : p.matches) m.matches.emplace_back(fm.idx1, fm.idx2);
    pairs.push_back(std::move(m));
  }
  // The keypoints alone: the refinement reads no maps or descriptors, and the refined file holds none.
  std::vector<FeatureArrays> keypoints(in.names.size());
  std::vector<int> orientation(in.names.size());
  std::vector<bool> fixed(in.names.size()), refine(in.names.size());
  for (size_t i = 0; i < in.names.size(); ++i) {
    const FeaturesFile* refined = done.Find(in.names[i]);
    fixed[i] = refined != nullptr;
    refine[i] = shard.Contains(i);
    keypoints[i] = fixed[i] ? refined->ReadKeypoints(in.names[i])
                            : features.Require(in.names[i], "run --stage extract first").ReadKeypoints(in.names[i]);
    orientation[i] = in.files[i].exif_orientation;
  }
  // One step per image giving references (from the features file, with an earlier run's refined image's moved
  // keypoints from its refined file; its map when they were not stored), one per image refined.
  ProgressLine progress("refining keypoints", 2 * static_cast<int>(in.names.size()));
  int steps = 0;
  std::vector<MovedKeypointFeatures> moved;
  const KeypointAdjustmentSummary summary = AdjustTrackedKeypoints(
      o.refinement, pairs, orientation,
      [&](int i) {
        progress.Update(++steps);
        const auto t1 = Clock::now();
        DenseFeatures map = matcher.ExtractDenseFeatures(DecodeImage(in.files[i].path, ImageColour::kGray),
                                                         orientation[i], o.refinement.feature_stride);
        s->seconds_refine_maps += SecondsSince(t1);
        ++s->refinement_maps;
        return map;
      },
      &keypoints, fixed, refine,
      [&](int i) {
        const std::string& name = in.names[i];
        const FeaturesFile* extracted = features.Find(name);
        KeypointFeatures f = extracted ? extracted->ReadKeypointFeatures(name) : KeypointFeatures{};
        // An earlier run's refined image: sampled at the keypoints before their refinement, but for those it moved.
        if (fixed[i]) f = ApplyMovedKeypointFeatures(std::move(f), done.Find(name)->ReadMovedKeypointFeatures(name));
        if (!f.empty()) progress.Update(++steps);
        return f;
      },
      &moved,
      [&](int i) {
        const std::string& name = in.names[i];
        const FeaturesFile* extracted = features.Find(name);
        const auto t1 = Clock::now();
        KeypointPatches p = extracted ? extracted->ReadKeypointPatches(name) : KeypointPatches{};
        if (p.Cover(o.refinement.feature_stride, o.refinement.featuremetric.max_shift)) {
          progress.Update(++steps);
          s->seconds_refine_patches += SecondsSince(t1);
          ++s->refinement_patches;
        }
        return p;
      });
  progress.Finish();
  s->num_tracks = summary.num_tracks;
  s->mean_refinement_shift = summary.mean_shift;
  s->seconds_refine += SecondsSince(t0);
  for (size_t i = 0; i < in.names.size(); ++i) {
    if (fixed[i] || !refine[i]) continue;
    const auto t1 = Clock::now();
    file.WriteKeypoints(in.names[i], keypoints[i], moved[i]);
    s->seconds_write += SecondsSince(t1);
    ++s->images_refined;
  }
}

}  // namespace

const ChoiceTable<PipelineStage>& PipelineStageChoices() {
  static const ChoiceTable<PipelineStage> kChoices = {{"all", PipelineStage::kAll},
                                                      {"extract", PipelineStage::kExtract},
                                                      {"match", PipelineStage::kMatch},
                                                      {"refine", PipelineStage::kRefine},
                                                      {"import", PipelineStage::kImport}};
  return kChoices;
}
PipelineStage ParsePipelineStage(const std::string& name) {
  return ParseChoice(PipelineStageChoices(), "--stage", name);
}
std::string PipelineStageName(PipelineStage stage) { return ChoiceName(PipelineStageChoices(), "--stage", stage); }

std::string MatchPipelineOptions::FeaturesPath() const {
  return features_path.empty() ? BesideDatabase(import.database_path, ".features.h5") : features_path;
}

std::string MatchPipelineOptions::MatchesPath() const {
  return matches_path.empty() ? BesideDatabase(import.database_path, ".matches.h5") : matches_path;
}

std::string MatchPipelineOptions::RefinedFeaturesPath() const {
  return refined_features_path.empty() ? BesideDatabase(import.database_path, ".refined.h5") : refined_features_path;
}

void MatchPipelineOptions::Check() const {
  if (pairs && !pairs_path.empty()) throw std::invalid_argument("pairs and --pairs_path: give one of them");
  if (num_neighbours < 1) throw std::invalid_argument("--num_neighbours must be >= 1");
  if (retrieval_sequential_overlap < 0) throw std::invalid_argument("--retrieval_sequential_overlap must be >= 0");
  if (sequential_overlap < 1) throw std::invalid_argument("--sequential_overlap must be >= 1");
  const Shard parsed = ParseShard(shard);
  if (parsed.sharded() && stage != PipelineStage::kExtract && stage != PipelineStage::kMatch &&
      stage != PipelineStage::kRefine) {
    throw std::invalid_argument("--shard needs --stage extract, match or refine (the import reads every shard file)");
  }
  if (feature_cache_size < 2)
    throw std::invalid_argument("--feature_cache_size must be >= 2 (the two images of a pair)");
  if (workers < 1 || workers > kMaxWorkers)
    throw std::invalid_argument("--workers must be in [1, " + std::to_string(kMaxWorkers) + "]");
  ImportOptionsOf(*this, nullptr).Check();
  if (FeaturesPath() == MatchesPath()) throw std::invalid_argument("--features_path and --matches_path must differ");
  if (RefinedFeaturesPath() == FeaturesPath() || RefinedFeaturesPath() == MatchesPath()) {
    throw std::invalid_argument("--refined_features_path must differ from --features_path and --matches_path");
  }
  if (stage == PipelineStage::kRefine && !refinement.enabled)
    throw std::invalid_argument("--stage refine needs --refine_keypoints 1");
  refinement.Check();
  matcher.Check();
}

std::string MatchPipelineSummary::ToString() const {
  std::ostringstream ss;
  ss << "SuperNCN match summary (model: " << model << ")\n"
     << "  images:            " << num_images << " (" << images_extracted << " extracted, " << images_in_file
     << " already in " << features_path << ")\n"
     << "  pairs:             " << num_pairs << " (" << pairs_matched << " matched, " << pairs_in_file << " already in "
     << matches_path << ")\n"
     << "  matches per pair:  " << (pairs_matched ? static_cast<double>(num_matches) / pairs_matched : 0.0) << "\n";
  if (images_refined > 0) {
    ss << "  refinement:        " << images_refined << " images written, " << num_tracks << " tracks, mean shift "
       << mean_refinement_shift << " network px, " << seconds_refine << " s (of which " << refinement_maps
       << " images' maps " << seconds_refine_maps << " s, " << refinement_patches << " images' stored windows "
       << seconds_refine_patches << " s)\n";
  }
  ss << "  time per stage" << (workers > 1 ? " (summed over " + std::to_string(workers) + " workers)" : "")
     << ":    decode " << seconds_decode << " s, encoder " << seconds_encoder << " s, read " << seconds_read
     << " s, NC " << seconds_nc << " s, merge " << seconds_merge << " s, SIFT " << seconds_sift << " s, files "
     << seconds_write << " s\n";
  if (import) ss << import->ToString();
  return ss.str();
}

namespace {

// The stage files as the run finds them, each opened once at start-up, read-only: opening checks a file's stamp, so
// files of other models or options are refused before the first write, not after hours of extraction. A shard
// leaves out the files that the shards beside it are writing (each of those checks its own).
struct ExistingFiles {
  FeatureFileSet features;
  std::optional<FeatureFileSet> refined;  // with refinement on
};

ExistingFiles OpenExistingFiles(const MatchPipelineOptions& o, const FileStamp& feature_stamp,
                                const FileStamp& match_stamp, const Shard& extracting, const Shard& matching,
                                const Shard& refining) {
  ExistingFiles files{FeatureFileSet(o.FeaturesPath(), feature_stamp, extracting), std::nullopt};
  for (const auto& path : FilesWithShardsExceptSiblings(o.MatchesPath(), matching)) {
    MatchesFile(path, match_stamp, /*writable=*/false);
  }
  if (o.refinement.enabled) {
    files.refined.emplace(o.RefinedFeaturesPath(), RefinedStamp(feature_stamp, match_stamp, o), refining);
  }
  return files;
}

// Keypoints that the database holds already stay only where this run's files hold the same ones (the import
// compares them exactly). An image that no features or refined file of this run holds got its keypoints elsewhere
// (COLMAP's SIFT, another tool or model): the import would refuse it after the extraction, so it is refused now,
// before the first file is written, unless --overwrite.
void RefuseForeignKeypoints(const MatchPipelineOptions& o, const RunInputs& in, const ExistingFiles& files) {
  const std::string& path = o.import.database_path;
  if (o.import.overwrite || !std::filesystem::is_regular_file(path)) return;
  const Database database = Database::Open(path, Database::Mode::kReadOnly);
  for (const auto& name : in.names) {
    const std::optional<Image> image = database.ReadImageWithName(name);
    if (!image || !database.ExistsKeypoints(image->image_id)) continue;
    if (files.features.Find(name) || (files.refined && files.refined->Find(name))) continue;
    throw DatabaseError(path + ": image '" + name + "' already has " +
                        std::to_string(database.ReadKeypoints(image->image_id).rows()) +
                        " keypoints that no features file of this run holds (another tool's, e.g. COLMAP's SIFT); "
                        "pass --overwrite to replace them and their matches, or another --database_path");
  }
}

// As for the matches (RequireEveryPairMatched): opening a features file and its shards writable, under their locks,
// drops the entries a killed stage left unfinished. Returns the files' paths.
std::vector<std::string> DropUnfinishedEntries(const std::string& path, const FileStamp& stamp) {
  const std::vector<std::string> paths = FilesWithShards(path);
  for (const auto& file : paths) {
    const DatabaseWriterLock lock(file);
    FeaturesFile(file, stamp, /*writable=*/true);
  }
  return paths;
}

// The import stage: every pair matched, every image's features (refined, with refinement on) whole, then the one
// database writer.
ImportSummary ImportStage(const MatchPipelineOptions& o, const RunInputs& in, const FileStamp& feature_stamp,
                          const FileStamp& match_stamp) {
  RequireEveryPairMatched(o.MatchesPath(), match_stamp, in.pairs);
  DropUnfinishedEntries(o.FeaturesPath(), feature_stamp);
  if (o.refinement.enabled) {
    const std::string refined_path = o.RefinedFeaturesPath();
    const FileStamp stamp = RefinedStamp(feature_stamp, match_stamp, o);
    if (DropUnfinishedEntries(refined_path, stamp).empty()) {
      throw InputFileError(refined_path + ": no refined features (run --stage refine first)");
    }
    const FeatureFileSet refined(refined_path, stamp);
    for (const auto& name : in.names) refined.Require(name, "run --stage refine");
  }
  return RunImport(ImportOptionsOf(o, &in));
}

}  // namespace

MatchPipelineSummary RunMatchPipeline(const MatchPipelineOptions& o) {
  o.Check();
  const PipelineStage stage = o.stage;
  const bool extract = stage == PipelineStage::kAll || stage == PipelineStage::kExtract;
  const bool match = stage == PipelineStage::kAll || stage == PipelineStage::kMatch;
  const bool refine = o.refinement.enabled && (stage == PipelineStage::kAll || stage == PipelineStage::kRefine);
  const bool import = stage == PipelineStage::kAll || stage == PipelineStage::kImport;
  MatchPipelineSummary summary;
  summary.features_path = o.FeaturesPath();
  summary.workers = o.workers;
  summary.matches_path = o.MatchesPath();

  // ---- Check everything before the first write: inputs, the database, weights, the files' stamps and locks.
  RunInputs in = ReadRunInputs(o);
  summary.num_images = static_cast<int>(in.names.size());
  summary.num_pairs = static_cast<int>(in.pairs.size());
  if (import) {
    CheckBeforeFirstWrite(o.import.database_path, in.names, !o.import.skip_verification, o.import.colmap_path);
    CheckDatabaseBeforeImport(ImportOptionsOf(o, &in), in.files);
  }
  const std::string weights = o.weights.empty() ? DefaultWeightsPath() : o.weights;
  SuperNCNMatcher matcher(o.matcher, weights, o.allow_untrained);
  summary.model = matcher.ModelFingerprint();
  const FileStamp feature_stamp{matcher.ModelFingerprint(), o.matcher.ExtractionStamp() + PipelineStamp(o)};
  const FileStamp match_stamp{matcher.ModelFingerprint(), o.matcher.MatchingStamp() + PipelineStamp(o)};
  const std::string refined_path = o.RefinedFeaturesPath();
  if (o.refinement.enabled) summary.refined_features_path = refined_path;
  const Shard shard = ParseShard(o.shard);
  const std::string own_features = ShardPath(summary.features_path, shard);
  const std::string own_matches = ShardPath(summary.matches_path, shard);
  const Shard extracting = extract ? shard : Shard{}, matching = match ? shard : Shard{};
  const Shard refining = refine ? shard : Shard{};
  StageTimes worker_times;  // of the stages' own workers' matchers (with more than one worker)
  {
    const ExistingFiles existing = OpenExistingFiles(o, feature_stamp, match_stamp, extracting, matching, refining);
    RefuseStaleEntries(in, existing.features);
    if (import) RefuseForeignKeypoints(o, in, existing);
  }
  if (extract) {
    const DatabaseWriterLock lock(own_features);
    FeaturesFile file(own_features, feature_stamp, /*writable=*/true);
    const FeatureFileSet done(summary.features_path, feature_stamp, extracting);
    StageWorkers workers(matcher, o, weights);
    ExtractImages(workers, in, shard, done, o.refinement, file, &summary);
    worker_times.Add(workers.Times());
  }
  if (match || refine || (import && UsesRetrieval(o))) {
    const FeatureFileSet features(summary.features_path, feature_stamp);  // as extraction left them
    if (UsesRetrieval(o)) {
      in.pairs = RetrievalPairsOf(o, in.names, features);
      summary.num_pairs = static_cast<int>(in.pairs.size());
    }
    if (match) {
      for (const auto& name : in.names) features.Require(name, "run --stage extract first");
      const DatabaseWriterLock lock(own_matches);
      MatchesFile file(own_matches, match_stamp, /*writable=*/true);
      std::vector<MatchesFile> done;
      for (const auto& path : FilesWithShardsExceptSiblings(summary.matches_path, matching)) {
        if (path != own_matches) done.emplace_back(path, match_stamp, /*writable=*/false);
      }
      StageWorkers workers(matcher, o, weights);
      MatchPairs(workers, in, shard, features, done, file, o.feature_cache_size, &summary);
      worker_times.Add(workers.Times());
    }
    if (refine) {
      const FileStamp stamp = RefinedStamp(feature_stamp, match_stamp, o);
      for (const auto& name : in.names) features.Require(name, "run --stage extract first");
      RequireEveryPairMatched(summary.matches_path, match_stamp, in.pairs, /*writable=*/!refining.sharded());
      const std::string own_refined = ShardPath(refined_path, refining);
      const DatabaseWriterLock lock(own_refined);
      FeaturesFile file(own_refined, stamp, /*writable=*/true);
      const FeatureFileSet done(refined_path, stamp, refining);
      RefineImages(matcher, o, in, refining, features, summary.features_path, summary.matches_path, done, file,
                   &summary);
    }
  }
  StageTimes st = matcher.stage_times();
  st.Add(worker_times);
  summary.seconds_decode += st.resize;
  summary.seconds_encoder = st.encoder;
  summary.seconds_nc = st.search + st.nc;
  summary.seconds_merge = st.merge;
  summary.seconds_sift = st.sift;
  if (import) summary.import = ImportStage(o, in, feature_stamp, match_stamp);
  return summary;
}

}  // namespace superncn
