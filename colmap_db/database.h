// A COLMAP database over the SQLite C API.
//
// Creates the COLMAP 3.8 layout (which every later release opens and migrates) or opens an existing file of any
// release from 3.8 to 4.x, detects its schema and writes only the columns that exist.
//
// Safety contract: callers validate their input before the first write; bulk writes go inside one Transaction per
// batch, so an interrupted run leaves only whole batches. Opening never changes the file (the journal mode is left as
// it is). Not thread-safe: use one Database per thread.
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "colmap_db/types.h"
#include "util/input_error.h"

struct sqlite3;
struct sqlite3_stmt;

namespace superncn {

// The schema generations the layer knows (COLMAP_DATABASE.md).
enum class SchemaVersion {
  kColmap38,   // 3.8 / 3.9: images carry prior_* columns
  kColmap310,  // 3.10 / 3.11: pose_priors table, no prior_* columns
  kColmap312,  // 3.12 / 3.13: rigs, rig_sensors, frames, frame_data
  kColmap4,    // 4.x: descriptors.type
};
std::string SchemaVersionName(SchemaVersion version);

// A database that cannot be used as asked: not COLMAP's, locked by another writer, unwritable, or holding rows that
// contradict the input; the message names the file.
class DatabaseError : public InputError {
 public:
  using InputError::InputError;
};

class Database {
 public:
  enum class Mode { kReadOnly, kReadWrite };

  // Creates a new database file with COLMAP 3.8's schema; throws if the file exists.
  static Database Create(const std::string& path);
  // Opens an existing database; throws DatabaseError naming the file when it is not a COLMAP database. In
  // kReadWrite mode, also throws when another process holds its write lock.
  static Database Open(const std::string& path, Mode mode);
  // Throws DatabaseError, before anything is written, when `path` could not be written: an existing file (or its
  // folder, where SQLite puts its journal) that is not writable, or a new file whose folder is missing or not
  // writable.
  static void CheckWritable(const std::string& path);

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  const std::string& path() const { return path_; }
  SchemaVersion schema() const { return schema_; }
  int user_version() const;
  // True when the database has the rigs/frames tables (3.12+).
  bool HasRigsAndFrames() const { return schema_ == SchemaVersion::kColmap312 || schema_ == SchemaVersion::kColmap4; }
  bool SupportsFloatDescriptors() const { return schema_ == SchemaVersion::kColmap4; }

  // RAII transaction: BEGIN IMMEDIATE on construction, ROLLBACK on destruction unless Commit() was called.
  class Transaction {
   public:
    explicit Transaction(Database* database);
    ~Transaction();
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void Commit();

   private:
    Database* database_;
    bool done_ = false;
  };

  // --- reads ---
  std::vector<Camera> ReadAllCameras() const;
  std::optional<Camera> ReadCamera(camera_t camera_id) const;
  std::vector<Image> ReadAllImages() const;
  std::optional<Image> ReadImageWithName(const std::string& name) const;
  bool ExistsKeypoints(image_t image_id) const;
  Keypoints ReadKeypoints(image_t image_id) const;  // empty (rows 0) when absent
  bool ExistsDescriptors(image_t image_id) const;
  Descriptors ReadDescriptors(image_t image_id) const;
  bool ExistsMatches(image_t image_id1, image_t image_id2) const;
  // Matches oriented as (image_id1, image_id2), whatever order they are stored in.
  FeatureMatches ReadMatches(image_t image_id1, image_t image_id2) const;
  // All pairs with a matches row, as stored (smaller id first).
  std::vector<std::pair<image_t, image_t>> ReadMatchedPairs() const;
  bool ExistsTwoViewGeometry(image_t image_id1, image_t image_id2) const;
  std::optional<TwoViewGeometry> ReadTwoViewGeometry(image_t image_id1, image_t image_id2) const;
  int NumRows(const std::string& table) const;

  // --- writes (validate first; wrap batches in a Transaction) ---
  camera_t WriteCamera(const Camera& camera);
  // Writes the image row and, where the schema has them, its rig/frame rows (one rig per camera, one frame per image).
  image_t WriteImage(const Image& image);
  void WriteKeypoints(image_t image_id, const Keypoints& keypoints);
  void WriteDescriptors(image_t image_id, const Descriptors& descriptors);
  // Stores matches under COLMAP's pair_id rule: swapped columns when image_id1 > image_id2.
  void WriteMatches(image_t image_id1, image_t image_id2, const FeatureMatches& matches);
  // The pair's matches row as given, whether or not it has one (its two-view geometry stays).
  void ReplaceMatches(image_t image_id1, image_t image_id2, const FeatureMatches& matches);
  void WriteTwoViewGeometry(image_t image_id1, image_t image_id2, const TwoViewGeometry& geometry);
  // Deletes the rows of one image's features (keypoints, descriptors) and every matches / two_view_geometries row
  // of a pair that contains it. Only for an explicit --overwrite.
  void DeleteFeaturesAndMatchesOfImage(image_t image_id);
  void DeleteMatchesAndGeometry(image_t image_id1, image_t image_id2);

 private:
  Database(sqlite3* db, std::string path);
  void DetectSchema();
  void Exec(const std::string& sql) const;
  // A matches row by `insert` ("INSERT" or "INSERT OR REPLACE").
  void WriteMatchesRow(const char* insert, image_t image_id1, image_t image_id2, const FeatureMatches& matches);
  bool HasTable(const std::string& table) const;
  bool HasColumn(const std::string& table, const std::string& column) const;
  [[noreturn]] void Fail(const std::string& what) const;

  sqlite3* db_ = nullptr;
  std::string path_;
  SchemaVersion schema_ = SchemaVersion::kColmap38;
  bool images_have_priors_ = true;
};

// The CREATE statements of COLMAP 3.8 (also used by tests to build the later layouts).
const char* Colmap38SchemaSql();

}  // namespace superncn
