#include "importer/importer.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>
#include <sstream>
#include <tuple>

#include "colmap_db/batched_transaction.h"
#include "colmap_db/colmap_runner.h"
#include "colmap_db/database.h"
#include "colmap_db/writer_lock.h"
#include "formats/colmap_text_format.h"
#include "formats/hloc_h5_format.h"
#include "formats/shards.h"
#include "util/image_files.h"
#include "util/logging.h"
#include "util/timer.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

// Keypoints inside the image: COLMAP's convention puts them in [0, width] x [0, height].
void CheckKeypointsInImage(const ImageFeatures& f, const ImageFileInfo& file) {
  const auto& kp = f.keypoints;
  for (int i = 0; i < kp.rows(); ++i) {
    const float x = kp.data[static_cast<size_t>(i) * kp.cols], y = kp.data[static_cast<size_t>(i) * kp.cols + 1];
    if (x < 0 || y < 0 || x > file.width || y > file.height) {
      throw InputFileError(f.source + ": keypoint " + std::to_string(i) + " (" + std::to_string(x) + ", " +
                           std::to_string(y) + ") lies outside image " + file.path + " of size " +
                           std::to_string(file.width) + "x" + std::to_string(file.height));
    }
  }
}

// Keeps the listed images and the requested pairs; every one of them must be in the data.
void KeepRequested(const ImportOptions& o, const std::vector<std::string>& listed, ImportData* data) {
  const std::string& source = o.format == ImportFormat::kColmapText ? o.keypoints_dir : o.features_path;
  if (!listed.empty()) {
    const std::set<std::string> keep(listed.begin(), listed.end());
    for (const auto& name : listed) {
      if (!data->features.count(name)) throw InputFileError(source + ": no features for listed image '" + name + "'");
    }
    for (auto it = data->features.begin(); it != data->features.end();) {
      it = keep.count(it->first) ? std::next(it) : data->features.erase(it);
    }
  }
  std::set<std::pair<std::string, std::string>> wanted;
  if (o.pairs) {
    for (const auto& [a, b] : *o.pairs) wanted.insert(a < b ? std::make_pair(a, b) : std::make_pair(b, a));
  }
  std::vector<PairMatches> pairs;
  for (auto& p : data->pairs) {
    // Pairs with an image that is not listed are left out; without a list, ValidateImportData names unknown images.
    if (!listed.empty() && (!data->features.count(p.name1) || !data->features.count(p.name2))) continue;
    if (o.pairs &&
        !wanted.erase(p.name1 < p.name2 ? std::make_pair(p.name1, p.name2) : std::make_pair(p.name2, p.name1))) {
      continue;
    }
    pairs.push_back(std::move(p));
  }
  if (!wanted.empty()) {
    throw InputFileError(o.matches_path + ": no matches for pair '" + wanted.begin()->first + "' '" +
                         wanted.begin()->second + "'" +
                         (wanted.size() > 1 ? " (and " + std::to_string(wanted.size() - 1) + " more)" : ""));
  }
  data->pairs = std::move(pairs);
}

ImportData ReadInput(const ImportOptions& o) {
  const std::vector<std::string> listed = ListedImages(o);
  ImportData data;
  if (o.format == ImportFormat::kColmapText) {
    const auto names = listed.empty() ? ListColmapTextFeatureNames(o.keypoints_dir) : listed;
    if (names.empty()) throw InputFileError(o.keypoints_dir + ": no '<image name>.txt' keypoint files");
    data = ReadColmapText(o.keypoints_dir, names, o.matches_path);
  } else {
    auto files = [&](const std::string& path) {
      std::vector<std::string> found = o.with_shards ? FilesWithShards(path) : std::vector<std::string>{path};
      if (found.empty()) throw InputFileError(path + ": no such file, and no shard files of it");
      return found;
    };
    data = ReadHlocH5(files(o.features_path), files(o.matches_path), o.import_descriptors);
  }
  KeepRequested(o, listed, &data);
  // One order however the pairs were split into files: COLMAP's RANSAC draws from one generator across the pairs it
  // verifies, so the order decides its results.
  std::sort(data.pairs.begin(), data.pairs.end(), [](const PairMatches& a, const PairMatches& b) {
    return std::tie(a.name1, a.name2) < std::tie(b.name1, b.name2);
  });
  if (!o.import_descriptors) {
    for (auto& [name, f] : data.features) f.descriptors = Descriptors{};
  }
  return data;
}

// Whether `inner` is `outer` or lies under it (as the paths resolve).
bool IsInside(const std::string& inner, const std::string& outer) {
  auto resolved = [](const std::string& path) {
    fs::path p = fs::weakly_canonical(fs::absolute(path)).lexically_normal();
    return p.filename().empty() ? p.parent_path() : p;  // no trailing separator
  };
  const fs::path a = resolved(inner), b = resolved(outer);
  auto ia = a.begin();
  for (auto ib = b.begin(); ib != b.end(); ++ib, ++ia) {
    if (ia == a.end() || *ia != *ib) return false;
  }
  return true;
}

}  // namespace

std::vector<std::string> ListedImages(const ImportOptions& o) {
  std::vector<std::string> listed;
  if (!o.image_list_path.empty()) listed = ReadImageList(o.image_list_path);
  if (o.image_names.empty()) return listed;
  if (listed.empty()) return o.image_names;
  const std::set<std::string> in_list(listed.begin(), listed.end());
  std::vector<std::string> both;
  for (const auto& name : o.image_names) {
    if (in_list.count(name)) both.push_back(name);
  }
  return both;
}

const ChoiceTable<ImportFormat>& ImportFormatChoices() {
  static const ChoiceTable<ImportFormat> kChoices = {{"colmap_text", ImportFormat::kColmapText},
                                                     {"hloc_h5", ImportFormat::kHlocH5}};
  return kChoices;
}
ImportFormat ParseImportFormat(const std::string& name) { return ParseChoice(ImportFormatChoices(), "--format", name); }

void ImportOptions::Check() const {
  auto need = [](const std::string& v, const char* field) {
    if (v.empty()) throw std::invalid_argument(std::string("--") + field + " is required");
  };
  need(database_path, "database_path");
  need(image_path, "image_path");
  need(matches_path, "matches_path");
  if (format == ImportFormat::kColmapText) {
    need(keypoints_dir, "keypoints_dir");
  } else {
    need(features_path, "features_path");
  }
  if (reconstruct && output_path.empty()) throw std::invalid_argument("--reconstruct needs --output_path");
  if (reconstruct && skip_verification)
    throw std::invalid_argument("--reconstruct needs verification (drop --skip_verification)");
  if (!register_into.empty()) {
    if (reconstruct) throw std::invalid_argument("--register_into and --reconstruct exclude each other");
    if (output_path.empty()) throw std::invalid_argument("--register_into needs --output_path");
    if (skip_verification) throw std::invalid_argument("--register_into needs verification (drop --skip_verification)");
    if (!IsColmapModel(register_into)) {
      throw std::invalid_argument(register_into +
                                  ": --register_into is not a COLMAP model (cameras, images, points3D)");
    }
    std::error_code ec;
    if (std::filesystem::equivalent(register_into, output_path, ec)) {
      throw std::invalid_argument("--output_path must differ from --register_into (the input model is kept as it is)");
    }
    if (IsInside(output_path, register_into)) {
      throw std::invalid_argument(output_path + ": --output_path lies inside the input model " + register_into +
                                  " (which is kept as it is); pass a folder outside it");
    }
    if (IsColmapModel(output_path) && !overwrite) {
      throw std::invalid_argument(output_path +
                                  ": --output_path already holds a model; pass another folder, or "
                                  "--overwrite to replace it");
    }
  }
  if (!output_path.empty() && fs::exists(output_path) && !fs::is_directory(output_path)) {
    throw std::invalid_argument(output_path + ": --output_path is a file, not a folder");
  }
  if (image_batch_size < 1) throw std::invalid_argument("--image_batch_size must be >= 1");
  if (pair_batch_size < 1) throw std::invalid_argument("--pair_batch_size must be >= 1");
  camera.Check();
  verification.Check();
  if (colmap_threads != -1 && colmap_threads < 1) throw std::invalid_argument("--colmap_threads must be -1 or >= 1");
  if (verification.num_threads != VerificationOptions{}.num_threads) {  // it would be silently replaced
    throw std::invalid_argument("ImportOptions: set colmap_threads, not verification.num_threads");
  }
}

std::string ImportSummary::ToString() const {
  std::ostringstream ss;
  ss << "Import summary\n"
     << "  images added:         " << images_added << "\n"
     << "  keypoints written:    " << keypoints_written << " images (" << keypoints_unchanged
     << " already in the database, unchanged)\n"
     << "  pairs written:        " << pairs_written << " (" << pairs_skipped << " already had matches, kept)\n"
     << "  matches written:      " << matches_written << "\n"
     << "  pairs verified:       " << pairs_verified << "\n"
     << "  time: read " << read_seconds << " s, write " << write_seconds << " s, verify " << verify_seconds
     << " s, map " << map_seconds << " s\n";
  if (reconstruction) ss << reconstruction->ToString();
  return ss.str();
}

namespace {

// What the import writes, decided before the first write: per planned image whether its keypoints are written and
// whether its existing features and matches are replaced first (--overwrite), per pair the same for its matches.
struct WriteDecisions {
  std::vector<bool> write_keypoints, replace_image, write_pair, replace_pair;
};

// Keypoints equal to the stored ones are kept; different ones are refused, or replaced with --overwrite (their
// matches with them). Pairs whose matches exist are skipped, or replaced with --overwrite.
WriteDecisions DecideWrites(const ImportOptions& options, const ImportData& data, const ImagePlan& plan,
                            Database* existing, ImportSummary* summary) {
  WriteDecisions d;
  d.write_keypoints.assign(plan.images.size(), true);
  d.replace_image.assign(plan.images.size(), false);
  std::set<std::string> replaced_names;
  for (size_t i = 0; i < plan.images.size(); ++i) {
    const PlannedImage& p = plan.images[i];
    if (p.existing_image_id < 0 || !existing->ExistsKeypoints(p.existing_image_id)) continue;
    const Keypoints stored = existing->ReadKeypoints(p.existing_image_id);
    const Keypoints& incoming = data.features.at(p.file.name).keypoints;
    if (stored.cols == incoming.cols && stored.data == incoming.data) {
      d.write_keypoints[i] = false;
      ++summary->keypoints_unchanged;
    } else if (options.overwrite) {
      d.replace_image[i] = true;
      replaced_names.insert(p.file.name);
    } else {
      throw DatabaseError(options.database_path + ": image '" + p.file.name + "' already has " +
                          std::to_string(stored.rows()) + " different keypoints; " +
                          data.features.at(p.file.name).source +
                          " would change them (pass --overwrite to replace them and their matches)");
    }
  }
  std::map<std::string, image_t> existing_ids;
  for (const auto& p : plan.images) {
    if (p.existing_image_id >= 0) existing_ids[p.file.name] = p.existing_image_id;
  }
  d.write_pair.assign(data.pairs.size(), true);
  d.replace_pair.assign(data.pairs.size(), false);
  for (size_t i = 0; i < data.pairs.size(); ++i) {
    const auto& pm = data.pairs[i];
    if (!existing_ids.count(pm.name1) || !existing_ids.count(pm.name2)) continue;
    if (replaced_names.count(pm.name1) || replaced_names.count(pm.name2)) continue;  // their matches are deleted
    if (!existing->ExistsMatches(existing_ids[pm.name1], existing_ids[pm.name2])) continue;
    if (options.overwrite) {
      d.replace_pair[i] = true;
    } else {
      d.write_pair[i] = false;
      ++summary->pairs_skipped;
    }
  }
  return d;
}

// The pairs of the input, for verification: all of them (written now or before), and those whose rows were there
// before this run.
struct PairsToVerify {
  std::vector<std::pair<std::string, std::string>> all, kept;
};

// The images with their keypoints and descriptors, then the matches, each in committed batches.
PairsToVerify WriteInBatches(const ImportOptions& options, const ImportData& data, const ImagePlan& plan,
                             const WriteDecisions& d, bool float_descriptors_fit, Database* db,
                             ImportSummary* summary) {
  bool warned_descriptors = false;
  const std::map<std::string, image_t> ids = WritePlannedImagesInBatches(
      db, plan, options.image_batch_size,
      [&](size_t i, image_t id) {
        const std::string& name = plan.images[i].file.name;
        if (d.replace_image[i]) db->DeleteFeaturesAndMatchesOfImage(id);
        if (!d.write_keypoints[i]) return;
        const ImageFeatures& f = data.features.at(name);
        db->WriteKeypoints(id, f.keypoints);
        const bool has_descriptors = f.descriptors.rows > 0;
        if (has_descriptors && (!f.descriptors.is_float || float_descriptors_fit)) {
          if (!db->ExistsDescriptors(id)) db->WriteDescriptors(id, f.descriptors);
        } else if (has_descriptors && !warned_descriptors) {
          Log(LogLevel::kWarning) << "note: float descriptors are not stored in a " << SchemaVersionName(db->schema())
                                  << " database (COLMAP needs none for verification and mapping)\n";
          warned_descriptors = true;
        }
        ++summary->keypoints_written;
      },
      &summary->images_added);
  PairsToVerify verify_pairs;
  BatchedTransaction batch(db, options.pair_batch_size);
  for (size_t i = 0; i < data.pairs.size(); ++i) {
    const auto& pm = data.pairs[i];
    verify_pairs.all.emplace_back(pm.name1, pm.name2);
    if (!d.write_pair[i]) {
      verify_pairs.kept.emplace_back(pm.name1, pm.name2);
      continue;
    }
    const image_t id1 = ids.at(pm.name1), id2 = ids.at(pm.name2);
    if (d.replace_pair[i]) db->DeleteMatchesAndGeometry(id1, id2);
    db->WriteMatches(id1, id2, pm.matches);
    ++summary->pairs_written;
    summary->matches_written += pm.matches.size();
    batch.Step();
  }
  batch.Finish();
  return verify_pairs;
}

// --register_into's model must be whole and of this database: image_registrator aborts on a truncated model and on
// one whose images (by id and name) the database does not hold.
void CheckModelOfDatabase(const ImportOptions& options, const Database* database) {
  if (options.register_into.empty()) return;
  for (const auto& [id, name] : ReadModelImages(options.register_into)) {
    const auto found = database ? database->ReadImageWithName(name) : std::nullopt;
    if (!found || found->image_id != id) {
      throw DatabaseError(options.register_into + ": the model's image '" + name + "' (id " + std::to_string(id) +
                          ") is not in " + options.database_path + (found ? " under that id" : "") +
                          ": --register_into needs a model of this database");
    }
  }
}

// A matches row that was in the database before this run.
struct KeptMatches {
  image_t image_id1 = 0, image_id2 = 0;
  FeatureMatches matches;
};

// The kept pairs that COLMAP has not verified yet, with their rows: its verification rewrites the matches of the
// pairs it verifies (those below min_num_inliers become empty), and rows that were there before are the user's.
std::vector<KeptMatches> UnverifiedKeptRows(const std::string& database_path,
                                            const std::vector<std::pair<std::string, std::string>>& kept_pairs) {
  std::vector<KeptMatches> rows;
  if (kept_pairs.empty()) return rows;
  const Database db = Database::Open(database_path, Database::Mode::kReadOnly);
  for (const auto& [a, b] : kept_pairs) {
    const auto ia = db.ReadImageWithName(a), ib = db.ReadImageWithName(b);
    if (!ia || !ib || db.ExistsTwoViewGeometry(ia->image_id, ib->image_id)) continue;
    rows.push_back({ia->image_id, ib->image_id, db.ReadMatches(ia->image_id, ib->image_id)});
  }
  return rows;
}

// Writes back every kept row that verification changed, in one transaction; returns how many.
int RestoreKeptRows(const std::string& database_path, const std::vector<KeptMatches>& rows) {
  if (rows.empty()) return 0;
  Database db = Database::Open(database_path, Database::Mode::kReadWrite);
  Database::Transaction transaction(&db);
  int restored = 0;
  for (const KeptMatches& row : rows) {
    if (db.ReadMatches(row.image_id1, row.image_id2) == row.matches) continue;
    db.ReplaceMatches(row.image_id1, row.image_id2, row.matches);
    ++restored;
  }
  transaction.Commit();
  return restored;
}

// COLMAP's verification of exactly these pairs (it skips the ones verified before; the rows of kept pairs stay as
// they were), then the mapper or the registration into an existing model when asked.
void VerifyAndMap(const ImportOptions& options, const ColmapRunner& colmap, const PairsToVerify& pairs,
                  ImportSummary* summary) {
  if (!options.skip_verification && !pairs.all.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    VerificationOptions verification = options.verification;
    verification.num_threads = options.colmap_threads;
    const std::vector<KeptMatches> kept = UnverifiedKeptRows(options.database_path, pairs.kept);
    summary->pairs_verified = VerifyPairs(colmap, options.database_path, pairs.all, verification);
    const int restored = RestoreKeptRows(options.database_path, kept);
    if (restored > 0) {
      Log(LogLevel::kInfo) << "kept " << restored << " matches rows from before this run as they were (COLMAP's "
                           << "verification rewrote them; their two-view geometries are its verdict)\n";
    }
    summary->verify_seconds = SecondsSince(t0);
  }
  if (options.reconstruct || !options.register_into.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    MapperOptions mapper = MapperOptions::ForIntrinsics(!options.camera.camera_params.empty());
    mapper.num_threads = options.colmap_threads;
    summary->reconstruction =
        options.reconstruct
            ? colmap.Map(options.database_path, options.image_path, options.output_path, mapper)
            : colmap.Register(options.database_path, options.register_into, options.output_path, mapper);
    summary->map_seconds = SecondsSince(t0);
  }
}

}  // namespace

void CheckDatabaseBeforeImport(const ImportOptions& options, const std::vector<ImageFileInfo>& files) {
  const std::string& path = options.database_path;
  if (!fs::exists(path)) {
    PlanImages(nullptr, options.camera, files);
    CheckModelOfDatabase(options, nullptr);
    return;
  }
  if (fs::is_directory(path)) throw DatabaseError(path + ": is a folder, not a database");
  const DatabaseWriterLock writer_lock(path, /*lock_file_itself=*/true);
  const Database database = Database::Open(path, Database::Mode::kReadWrite);
  PlanImages(&database, options.camera, files);
  CheckModelOfDatabase(options, &database);
}

ImportSummary RunImport(const ImportOptions& options) {
  options.Check();
  ImportSummary summary;
  auto t0 = std::chrono::steady_clock::now();

  // ---- 1. Read and validate everything; nothing is written before this block ends.
  ImportData data = ReadInput(options);
  ValidateImportData(data);
  std::vector<ImageFileInfo> files;
  std::vector<std::string> names;
  for (const auto& [name, f] : data.features) {
    files.push_back(ReadImageFileInfo(options.image_path, name));
    CheckKeypointsInImage(f, files.back());
    names.push_back(name);
  }
  const std::optional<ColmapRunner> colmap =
      CheckBeforeFirstWrite(options.database_path, names, !options.skip_verification, options.colmap_path);
  const DatabaseWriterLock writer_lock(options.database_path, /*lock_file_itself=*/true);
  std::optional<Database> existing;
  if (fs::exists(options.database_path))
    existing.emplace(Database::Open(options.database_path, Database::Mode::kReadWrite));
  const ImagePlan plan = PlanImages(existing ? &*existing : nullptr, options.camera, files);
  CheckModelOfDatabase(options, existing ? &*existing : nullptr);
  const bool float_descriptors_fit = existing ? existing->SupportsFloatDescriptors() : false;
  const WriteDecisions decisions = DecideWrites(options, data, plan, existing ? &*existing : nullptr, &summary);
  summary.read_seconds = SecondsSince(t0);

  // ---- 2. Write in committed batches.
  t0 = std::chrono::steady_clock::now();
  Database db = existing ? std::move(*existing) : Database::Create(options.database_path);
  const auto verify_pairs = WriteInBatches(options, data, plan, decisions, float_descriptors_fit, &db, &summary);
  summary.write_seconds = SecondsSince(t0);

  // ---- 3. Verification and mapping.
  if (colmap) VerifyAndMap(options, *colmap, verify_pairs, &summary);
  return summary;
}

}  // namespace superncn
