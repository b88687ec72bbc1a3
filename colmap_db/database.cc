#include "colmap_db/database.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "util/files.h"

namespace superncn {
namespace {

// How long a commit waits for readers (COLMAP's GUI, a progress monitor) and the lock check for another writer.
constexpr int kBusyTimeoutMs = 2000;

bool FileExists(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0;
}

// A prepared statement that finalizes itself.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql, const std::string& db_path) : db_(db), db_path_(db_path) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
      throw DatabaseError(db_path + ": cannot prepare '" + sql + "': " + sqlite3_errmsg(db));
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void Bind(int i, int64_t v) { Check(sqlite3_bind_int64(stmt_, i, v)); }
  void Bind(int i, double v) { Check(sqlite3_bind_double(stmt_, i, v)); }
  void Bind(int i, const std::string& v) { Check(sqlite3_bind_text(stmt_, i, v.c_str(), -1, SQLITE_TRANSIENT)); }
  void BindBlob(int i, const void* data, size_t bytes) {
    Check(bytes == 0 ? sqlite3_bind_zeroblob(stmt_, i, 0)
                     : sqlite3_bind_blob(stmt_, i, data, static_cast<int>(bytes), SQLITE_STATIC));
  }
  void BindNull(int i) { Check(sqlite3_bind_null(stmt_, i)); }
  // Returns true while a row is available.
  bool Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw DatabaseError(db_path_ + ": " + sqlite3_errmsg(db_));
  }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  std::string Text(int col) const {
    const auto* p = sqlite3_column_text(stmt_, col);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  template <typename T>
  std::vector<T> Blob(int col) const {
    const int bytes = sqlite3_column_bytes(stmt_, col);
    std::vector<T> out(bytes / sizeof(T));
    if (bytes > 0) std::memcpy(out.data(), sqlite3_column_blob(stmt_, col), out.size() * sizeof(T));
    return out;
  }

 private:
  void Check(int rc) {
    if (rc != SQLITE_OK) throw DatabaseError(db_path_ + ": bind failed: " + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  const std::string& db_path_;
};

std::vector<uint32_t> MatchesToBlob(const FeatureMatches& matches, bool swap) {
  std::vector<uint32_t> blob(2 * matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    blob[2 * i] = swap ? matches[i].idx2 : matches[i].idx1;
    blob[2 * i + 1] = swap ? matches[i].idx1 : matches[i].idx2;
  }
  return blob;
}

FeatureMatches BlobToMatches(const std::vector<uint32_t>& blob, bool swap) {
  FeatureMatches matches(blob.size() / 2);
  for (size_t i = 0; i < matches.size(); ++i) {
    matches[i].idx1 = swap ? blob[2 * i + 1] : blob[2 * i];
    matches[i].idx2 = swap ? blob[2 * i] : blob[2 * i + 1];
  }
  return matches;
}

// Transposes a 3x3 row-major matrix (F and E change to their transpose when the pair is swapped).
std::array<double, 9> Transpose3x3(const std::array<double, 9>& m) {
  return {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]};
}

// Inverse of a 3x3 row-major matrix (H of the swapped pair maps image 2 to image 1).
std::array<double, 9> Invert3x3(const std::array<double, 9>& m) {
  const double c00 = m[4] * m[8] - m[5] * m[7], c01 = m[5] * m[6] - m[3] * m[8], c02 = m[3] * m[7] - m[4] * m[6];
  const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
  const double s = 1.0 / det;
  return {c00 * s, (m[2] * m[7] - m[1] * m[8]) * s, (m[1] * m[5] - m[2] * m[4]) * s,
          c01 * s, (m[0] * m[8] - m[2] * m[6]) * s, (m[2] * m[3] - m[0] * m[5]) * s,
          c02 * s, (m[1] * m[6] - m[0] * m[7]) * s, (m[0] * m[4] - m[1] * m[3]) * s};
}

// Inverts the relative pose (q, t) -> (q^-1, -R^T t) for a swapped pair.
void InvertPose(std::array<double, 4>* q, std::array<double, 3>* t) {
  const double w = (*q)[0], x = (*q)[1], y = (*q)[2], z = (*q)[3];
  const double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                       2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                       2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
  const std::array<double, 3> t0 = *t;
  for (int i = 0; i < 3; ++i) (*t)[i] = -(R[0 + i] * t0[0] + R[3 + i] * t0[1] + R[6 + i] * t0[2]);
  *q = {w, -x, -y, -z};
}

}  // namespace

const char* Colmap38SchemaSql() {
  return R"SQL(
CREATE TABLE IF NOT EXISTS cameras (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, model INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB, prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL, prior_qw REAL, prior_qx REAL, prior_qy REAL, prior_qz REAL, prior_tx REAL, prior_ty REAL, prior_tz REAL, CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647), FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
CREATE TABLE IF NOT EXISTS keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);
PRAGMA user_version = 3800;
)SQL";
}

std::string SchemaVersionName(SchemaVersion version) {
  switch (version) {
    case SchemaVersion::kColmap38:
      return "COLMAP 3.8/3.9";
    case SchemaVersion::kColmap310:
      return "COLMAP 3.10/3.11";
    case SchemaVersion::kColmap312:
      return "COLMAP 3.12/3.13";
    case SchemaVersion::kColmap4:
      return "COLMAP 4.x";
  }
  return "unknown";
}

Database::Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}

Database::Database(Database&& other) noexcept { *this = std::move(other); }

Database& Database::operator=(Database&& other) noexcept {
  if (this != &other) {
    if (db_) sqlite3_close_v2(db_);
    db_ = other.db_;
    other.db_ = nullptr;
    path_ = std::move(other.path_);
    schema_ = other.schema_;
    images_have_priors_ = other.images_have_priors_;
  }
  return *this;
}

Database::~Database() {
  if (db_) sqlite3_close_v2(db_);
}

void Database::Fail(const std::string& what) const { throw DatabaseError(path_ + ": " + what); }

void Database::Exec(const std::string& sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    Fail(msg);
  }
}

Database Database::Create(const std::string& path) {
  if (FileExists(path)) throw DatabaseError(path + ": cannot create, the file exists");
  // The schema goes into a file beside `path` that is linked into place once whole: a run killed while creating
  // leaves no database or a COLMAP one, never the empty file SQLite makes first (COLMAP opens it, a rerun refuses).
  const std::string creating = CreatingPathOf(path);
  std::remove(creating.c_str());  // left by a killed run; the caller holds the database's writer lock
  {
    sqlite3* db = nullptr;
    if (sqlite3_open_v2(creating.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
      const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
      sqlite3_close_v2(db);
      std::remove(creating.c_str());
      throw DatabaseError(path + ": cannot create database: " + msg);
    }
    Database schema(db, creating);
    try {
      schema.Exec(std::string("BEGIN;") + Colmap38SchemaSql() + "COMMIT;");
    } catch (const DatabaseError& e) {
      std::remove(creating.c_str());
      throw DatabaseError(path + ": cannot create database: " + e.what());
    }
  }
  if (const int error = LinkWholeFileIntoPlace(creating, path)) {
    throw DatabaseError(path + ": cannot create database: " + std::strerror(error));
  }
  return Open(path, Mode::kReadWrite);
}

Database Database::Open(const std::string& path, Mode mode) {
  if (!FileExists(path)) throw DatabaseError(path + ": no such database file");
  sqlite3* db = nullptr;
  const int flags = mode == Mode::kReadOnly ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close_v2(db);
    throw DatabaseError(path + ": cannot open database: " + msg);
  }
  Database database(db, path);
  sqlite3_busy_timeout(db, kBusyTimeoutMs);
  database.DetectSchema();
  if (mode == Mode::kReadWrite) {
    // Refuse a database another process is writing (COLMAP's GUI or a running matcher): BEGIN IMMEDIATE takes the
    // RESERVED lock without changing the file.
    char* err = nullptr;
    if (sqlite3_exec(db, "BEGIN IMMEDIATE; ROLLBACK;", nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string msg = err ? err : "";
      sqlite3_free(err);
      throw DatabaseError(path + ": the database is locked by another process (" + msg +
                          "); close COLMAP or the other writer first");
    }
  }
  return database;
}

void Database::CheckWritable(const std::string& path) {
  std::string folder = path.find('/') == std::string::npos ? "." : path.substr(0, path.rfind('/'));
  if (folder.empty()) folder = "/";
  if (FileExists(path) && access(path.c_str(), W_OK) != 0) {
    throw DatabaseError(path + ": the database is not writable (" + std::strerror(errno) + ")");
  }
  struct stat st {};
  if (stat(folder.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    throw DatabaseError(path + ": its folder " + folder + " does not exist");
  }
  if (access(folder.c_str(), W_OK) != 0) {
    throw DatabaseError(path + ": its folder " + folder + " is not writable (" + std::strerror(errno) +
                        "), and SQLite writes its journal there");
  }
}

bool Database::HasTable(const std::string& table) const {
  Statement stmt(db_, "SELECT 1 FROM sqlite_master WHERE type='table' AND name=?", path_);
  stmt.Bind(1, table);
  return stmt.Step();
}

bool Database::HasColumn(const std::string& table, const std::string& column) const {
  Statement stmt(db_, "PRAGMA table_info(" + table + ")", path_);
  while (stmt.Step()) {
    if (stmt.Text(1) == column) return true;
  }
  return false;
}

void Database::DetectSchema() {
  try {
    for (const char* table : {"cameras", "images", "keypoints", "matches", "two_view_geometries"}) {
      if (!HasTable(table)) Fail(std::string("not a COLMAP database (no table '") + table + "')");
    }
  } catch (const DatabaseError& e) {
    const std::string what = e.what();
    if (what.find("not a COLMAP database") != std::string::npos) throw;
    Fail("not a COLMAP database (" + what + ")");
  }
  images_have_priors_ = HasColumn("images", "prior_qw");
  if (HasTable("descriptors") && HasColumn("descriptors", "type")) {
    schema_ = SchemaVersion::kColmap4;
  } else if (HasTable("frames") && HasTable("frame_data") && HasTable("rigs")) {
    schema_ = SchemaVersion::kColmap312;
  } else if (!images_have_priors_) {
    schema_ = SchemaVersion::kColmap310;
  } else {
    schema_ = SchemaVersion::kColmap38;
  }
}

int Database::user_version() const {
  Statement stmt(db_, "PRAGMA user_version", path_);
  return stmt.Step() ? static_cast<int>(stmt.Int(0)) : 0;
}

Database::Transaction::Transaction(Database* database) : database_(database) { database_->Exec("BEGIN IMMEDIATE"); }

Database::Transaction::~Transaction() {
  if (!done_) sqlite3_exec(database_->db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

void Database::Transaction::Commit() {
  database_->Exec("COMMIT");
  done_ = true;
}

// ---------------------------------------------------------------- reads

std::vector<Camera> Database::ReadAllCameras() const {
  Statement stmt(db_, "SELECT camera_id, model, width, height, params, prior_focal_length FROM cameras", path_);
  std::vector<Camera> cameras;
  while (stmt.Step()) {
    Camera c;
    c.camera_id = stmt.Int(0);
    c.model = static_cast<CameraModel>(stmt.Int(1));
    c.width = static_cast<int>(stmt.Int(2));
    c.height = static_cast<int>(stmt.Int(3));
    c.params = stmt.Blob<double>(4);
    c.prior_focal_length = stmt.Int(5) != 0;
    cameras.push_back(std::move(c));
  }
  return cameras;
}

std::optional<Camera> Database::ReadCamera(camera_t camera_id) const {
  for (auto& c : ReadAllCameras()) {
    if (c.camera_id == camera_id) return c;
  }
  return std::nullopt;
}

std::vector<Image> Database::ReadAllImages() const {
  Statement stmt(db_, "SELECT image_id, name, camera_id FROM images ORDER BY image_id", path_);
  std::vector<Image> images;
  while (stmt.Step()) images.push_back(Image{stmt.Int(0), stmt.Text(1), stmt.Int(2)});
  return images;
}

std::optional<Image> Database::ReadImageWithName(const std::string& name) const {
  Statement stmt(db_, "SELECT image_id, name, camera_id FROM images WHERE name=?", path_);
  stmt.Bind(1, name);
  if (!stmt.Step()) return std::nullopt;
  return Image{stmt.Int(0), stmt.Text(1), stmt.Int(2)};
}

bool Database::ExistsKeypoints(image_t image_id) const {
  Statement stmt(db_, "SELECT 1 FROM keypoints WHERE image_id=?", path_);
  stmt.Bind(1, image_id);
  return stmt.Step();
}

Keypoints Database::ReadKeypoints(image_t image_id) const {
  Statement stmt(db_, "SELECT rows, cols, data FROM keypoints WHERE image_id=?", path_);
  stmt.Bind(1, image_id);
  Keypoints kp;
  if (!stmt.Step()) return kp;
  kp.cols = static_cast<int>(stmt.Int(1));
  kp.data = stmt.Blob<float>(2);
  if (kp.data.size() != static_cast<size_t>(stmt.Int(0) * stmt.Int(1))) {
    Fail("keypoints blob of image " + std::to_string(image_id) + " does not match rows x cols");
  }
  return kp;
}

bool Database::ExistsDescriptors(image_t image_id) const {
  Statement stmt(db_, "SELECT 1 FROM descriptors WHERE image_id=?", path_);
  stmt.Bind(1, image_id);
  return stmt.Step();
}

Descriptors Database::ReadDescriptors(image_t image_id) const {
  const bool typed = SupportsFloatDescriptors();
  Statement stmt(
      db_, std::string("SELECT rows, cols, data") + (typed ? ", type" : "") + " FROM descriptors WHERE image_id=?",
      path_);
  stmt.Bind(1, image_id);
  Descriptors d;
  if (!stmt.Step()) return d;
  d.rows = static_cast<int>(stmt.Int(0));
  d.cols = static_cast<int>(stmt.Int(1));
  const size_t n = static_cast<size_t>(d.rows) * d.cols;
  const auto bytes = stmt.Blob<uint8_t>(2);
  if (bytes.size() == n * sizeof(float) && n > 0 && (typed || bytes.size() != n)) {
    d.is_float = true;
    d.data_f32.resize(n);
    std::memcpy(d.data_f32.data(), bytes.data(), bytes.size());
  } else if (bytes.size() == n) {
    d.data_u8 = bytes;
  } else {
    Fail("descriptors blob of image " + std::to_string(image_id) + " does not match rows x cols");
  }
  return d;
}

bool Database::ExistsMatches(image_t image_id1, image_t image_id2) const {
  Statement stmt(db_, "SELECT 1 FROM matches WHERE pair_id=?", path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  return stmt.Step();
}

FeatureMatches Database::ReadMatches(image_t image_id1, image_t image_id2) const {
  Statement stmt(db_, "SELECT rows, cols, data FROM matches WHERE pair_id=?", path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  if (!stmt.Step()) return {};
  return BlobToMatches(stmt.Blob<uint32_t>(2), SwapImagePair(image_id1, image_id2));
}

std::vector<std::pair<image_t, image_t>> Database::ReadMatchedPairs() const {
  Statement stmt(db_, "SELECT pair_id FROM matches", path_);
  std::vector<std::pair<image_t, image_t>> pairs;
  while (stmt.Step()) pairs.push_back(PairIdToImagePair(stmt.Int(0)));
  return pairs;
}

bool Database::ExistsTwoViewGeometry(image_t image_id1, image_t image_id2) const {
  Statement stmt(db_, "SELECT 1 FROM two_view_geometries WHERE pair_id=?", path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  return stmt.Step();
}

std::optional<TwoViewGeometry> Database::ReadTwoViewGeometry(image_t image_id1, image_t image_id2) const {
  Statement stmt(db_, "SELECT data, config, F, E, H, qvec, tvec FROM two_view_geometries WHERE pair_id=?", path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  if (!stmt.Step()) return std::nullopt;
  const bool swap = SwapImagePair(image_id1, image_id2);
  TwoViewGeometry g;
  g.inlier_matches = BlobToMatches(stmt.Blob<uint32_t>(0), swap);
  g.config = static_cast<TwoViewConfig>(stmt.Int(1));
  auto read9 = [&](int col) -> std::optional<std::array<double, 9>> {
    const auto v = stmt.Blob<double>(col);
    if (v.size() != 9) return std::nullopt;
    std::array<double, 9> m;
    std::copy(v.begin(), v.end(), m.begin());
    return m;
  };
  g.F = read9(2);
  g.E = read9(3);
  g.H = read9(4);
  const auto q = stmt.Blob<double>(5);
  if (q.size() == 4) g.qvec = std::array<double, 4>{q[0], q[1], q[2], q[3]};
  const auto t = stmt.Blob<double>(6);
  if (t.size() == 3) g.tvec = std::array<double, 3>{t[0], t[1], t[2]};
  if (swap) {
    if (g.F) g.F = Transpose3x3(*g.F);
    if (g.E) g.E = Transpose3x3(*g.E);
    if (g.H) g.H = Invert3x3(*g.H);
    if (g.qvec && g.tvec) InvertPose(&*g.qvec, &*g.tvec);
  }
  return g;
}

int Database::NumRows(const std::string& table) const {
  if (!HasTable(table)) return 0;
  Statement stmt(db_, "SELECT COUNT(*) FROM " + table, path_);
  return stmt.Step() ? static_cast<int>(stmt.Int(0)) : 0;
}

// ---------------------------------------------------------------- writes

camera_t Database::WriteCamera(const Camera& camera) {
  if (static_cast<int>(camera.params.size()) != CameraModelNumParams(camera.model)) {
    Fail("camera model " + CameraModelName(camera.model) + " needs " +
         std::to_string(CameraModelNumParams(camera.model)) + " params, got " + std::to_string(camera.params.size()));
  }
  Statement stmt(
      db_,
      camera.camera_id >= 0
          ? "INSERT INTO cameras(camera_id, model, width, height, params, prior_focal_length) VALUES(?6,?1,?2,?3,?4,?5)"
          : "INSERT INTO cameras(model, width, height, params, prior_focal_length) VALUES(?1,?2,?3,?4,?5)",
      path_);
  stmt.Bind(1, static_cast<int64_t>(camera.model));
  stmt.Bind(2, static_cast<int64_t>(camera.width));
  stmt.Bind(3, static_cast<int64_t>(camera.height));
  stmt.BindBlob(4, camera.params.data(), camera.params.size() * sizeof(double));
  stmt.Bind(5, static_cast<int64_t>(camera.prior_focal_length ? 1 : 0));
  if (camera.camera_id >= 0) stmt.Bind(6, camera.camera_id);
  stmt.Step();
  return sqlite3_last_insert_rowid(db_);
}

image_t Database::WriteImage(const Image& image) {
  Statement stmt(db_,
                 image.image_id >= 0 ? "INSERT INTO images(image_id, name, camera_id) VALUES(?3, ?1, ?2)"
                                     : "INSERT INTO images(name, camera_id) VALUES(?1, ?2)",
                 path_);
  stmt.Bind(1, image.name);
  stmt.Bind(2, image.camera_id);
  if (image.image_id >= 0) stmt.Bind(3, image.image_id);
  stmt.Step();
  const image_t image_id = sqlite3_last_insert_rowid(db_);

  // 3.12+: once a database has frames, every image needs one (one rig per camera, one frame per image).
  if (HasRigsAndFrames() && NumRows("frames") > 0) {
    int64_t rig_id = -1;
    {
      Statement find(db_, "SELECT rig_id FROM rigs WHERE ref_sensor_id=? AND ref_sensor_type=0", path_);
      find.Bind(1, image.camera_id);
      if (find.Step()) rig_id = find.Int(0);
    }
    if (rig_id < 0) {
      Statement rig(db_, "INSERT INTO rigs(ref_sensor_id, ref_sensor_type) VALUES(?, 0)", path_);
      rig.Bind(1, image.camera_id);
      rig.Step();
      rig_id = sqlite3_last_insert_rowid(db_);
    }
    Statement frame(db_, "INSERT INTO frames(rig_id) VALUES(?)", path_);
    frame.Bind(1, rig_id);
    frame.Step();
    const int64_t frame_id = sqlite3_last_insert_rowid(db_);
    Statement data(db_, "INSERT INTO frame_data(frame_id, data_id, sensor_id, sensor_type) VALUES(?, ?, ?, 0)", path_);
    data.Bind(1, frame_id);
    data.Bind(2, image_id);
    data.Bind(3, image.camera_id);
    data.Step();
  }
  return image_id;
}

void Database::WriteKeypoints(image_t image_id, const Keypoints& keypoints) {
  if (keypoints.cols != 2 && keypoints.cols != 4 && keypoints.cols != 6) {
    Fail("keypoints must have 2, 4 or 6 columns, got " + std::to_string(keypoints.cols));
  }
  if (keypoints.data.size() % keypoints.cols != 0) Fail("keypoint data is not a whole number of rows");
  Statement stmt(db_, "INSERT INTO keypoints(image_id, rows, cols, data) VALUES(?,?,?,?)", path_);
  stmt.Bind(1, image_id);
  stmt.Bind(2, static_cast<int64_t>(keypoints.rows()));
  stmt.Bind(3, static_cast<int64_t>(keypoints.cols));
  stmt.BindBlob(4, keypoints.data.data(), keypoints.data.size() * sizeof(float));
  stmt.Step();
}

void Database::WriteDescriptors(image_t image_id, const Descriptors& d) {
  const size_t n = static_cast<size_t>(d.rows) * d.cols;
  if (d.is_float && !SupportsFloatDescriptors()) {
    Fail("float32 descriptors need a COLMAP 4.x database (descriptors.type); this is " + SchemaVersionName(schema_));
  }
  if ((d.is_float ? d.data_f32.size() : d.data_u8.size()) != n) Fail("descriptor data does not match rows x cols");
  const bool typed = SupportsFloatDescriptors();
  Statement stmt(db_,
                 typed ? "INSERT INTO descriptors(image_id, rows, cols, data, type) VALUES(?,?,?,?,?)"
                       : "INSERT INTO descriptors(image_id, rows, cols, data) VALUES(?,?,?,?)",
                 path_);
  stmt.Bind(1, image_id);
  stmt.Bind(2, static_cast<int64_t>(d.rows));
  stmt.Bind(3, static_cast<int64_t>(d.cols));
  if (d.is_float) {
    stmt.BindBlob(4, d.data_f32.data(), n * sizeof(float));
  } else {
    stmt.BindBlob(4, d.data_u8.data(), n);
  }
  if (typed) stmt.Bind(5, static_cast<int64_t>(-1));  // -1: undefined (not SIFT)
  stmt.Step();
}

void Database::WriteMatchesRow(const char* insert, image_t image_id1, image_t image_id2,
                               const FeatureMatches& matches) {
  if (image_id1 == image_id2) Fail("cannot match image " + std::to_string(image_id1) + " with itself");
  const auto blob = MatchesToBlob(matches, SwapImagePair(image_id1, image_id2));
  Statement stmt(db_, std::string(insert) + " INTO matches(pair_id, rows, cols, data) VALUES(?,?,2,?)", path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  stmt.Bind(2, static_cast<int64_t>(matches.size()));
  stmt.BindBlob(3, blob.data(), blob.size() * sizeof(uint32_t));
  stmt.Step();
}

void Database::WriteMatches(image_t image_id1, image_t image_id2, const FeatureMatches& matches) {
  WriteMatchesRow("INSERT", image_id1, image_id2, matches);
}

void Database::ReplaceMatches(image_t image_id1, image_t image_id2, const FeatureMatches& matches) {
  WriteMatchesRow("INSERT OR REPLACE", image_id1, image_id2, matches);
}

void Database::WriteTwoViewGeometry(image_t image_id1, image_t image_id2, const TwoViewGeometry& g) {
  const bool swap = SwapImagePair(image_id1, image_id2);
  const auto blob = MatchesToBlob(g.inlier_matches, swap);
  Statement stmt(db_,
                 "INSERT INTO two_view_geometries(pair_id, rows, cols, data, config, F, E, H, qvec, tvec) "
                 "VALUES(?,?,2,?,?,?,?,?,?,?)",
                 path_);
  stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
  stmt.Bind(2, static_cast<int64_t>(g.inlier_matches.size()));
  stmt.BindBlob(3, blob.data(), blob.size() * sizeof(uint32_t));
  stmt.Bind(4, static_cast<int64_t>(g.config));
  // The stored orientation is (smaller id, larger id): a swapped pair stores F^T, E^T, H^-1 and the inverse pose.
  std::optional<std::array<double, 9>> F = g.F, E = g.E, H = g.H;
  std::optional<std::array<double, 4>> qvec = g.qvec;
  std::optional<std::array<double, 3>> tvec = g.tvec;
  if (swap) {
    if (F) F = Transpose3x3(*F);
    if (E) E = Transpose3x3(*E);
    if (H) H = Invert3x3(*H);
    if (qvec && tvec) {
      InvertPose(&*qvec, &*tvec);
    } else {
      qvec.reset();
      tvec.reset();
    }
  }
  // Pointers, not copies: the blobs are bound without copying (SQLITE_STATIC) and must live until Step().
  int col = 5;
  for (const auto* m : {&F, &E, &H}) {
    if (*m) {
      stmt.BindBlob(col, (*m)->data(), 9 * sizeof(double));
    } else {
      stmt.BindNull(col);
    }
    ++col;
  }
  if (qvec) {
    stmt.BindBlob(8, qvec->data(), 4 * sizeof(double));
  } else {
    stmt.BindNull(8);
  }
  if (tvec) {
    stmt.BindBlob(9, tvec->data(), 3 * sizeof(double));
  } else {
    stmt.BindNull(9);
  }
  stmt.Step();
}

void Database::DeleteMatchesAndGeometry(image_t image_id1, image_t image_id2) {
  for (const char* table : {"matches", "two_view_geometries"}) {
    Statement stmt(db_, std::string("DELETE FROM ") + table + " WHERE pair_id=?", path_);
    stmt.Bind(1, ImagePairToPairId(image_id1, image_id2));
    stmt.Step();
  }
}

void Database::DeleteFeaturesAndMatchesOfImage(image_t image_id) {
  for (const char* table : {"keypoints", "descriptors"}) {
    Statement stmt(db_, std::string("DELETE FROM ") + table + " WHERE image_id=?", path_);
    stmt.Bind(1, image_id);
    stmt.Step();
  }
  // pair_id = id1 * K + id2 with id1 < id2: the image is id1 when pair_id / K == id, id2 when pair_id % K == id.
  for (const char* table : {"matches", "two_view_geometries"}) {
    Statement stmt(
        db_, std::string("DELETE FROM ") + table + " WHERE pair_id / 2147483647 = ?1 OR pair_id % 2147483647 = ?1",
        path_);
    stmt.Bind(1, image_id);
    stmt.Step();
  }
}

}  // namespace superncn
