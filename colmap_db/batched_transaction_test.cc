#include "colmap_db/batched_transaction.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/test_support.h"

namespace superncn {
namespace {

using testing::CountRows;  // a fresh connection: it sees only committed rows
using testing::TempDir;

Camera MakeCamera() {
  Camera c;
  c.model = CameraModel::kSimplePinhole;
  c.width = 64;
  c.height = 48;
  c.params = {60, 32, 24};
  return c;
}

TEST(BatchedTransaction, CommitsWholeBatchesAndRollsTheOpenOneBack) {
  TempDir dir;
  const std::string path = dir.File("a.db");
  Database db = Database::Create(path);
  {
    BatchedTransaction batches(&db, 2);
    for (int i = 0; i < 3; ++i) {
      db.WriteCamera(MakeCamera());
      batches.Step();
    }
    EXPECT_EQ(CountRows(path, "cameras"), 2);  // the third is in the open batch
  }                                            // destroyed without Finish(): an interrupted run
  EXPECT_EQ(CountRows(path, "cameras"), 2);
  EXPECT_EQ(db.NumRows("cameras"), 2);
}

TEST(BatchedTransaction, FinishCommitsThePartialBatch) {
  TempDir dir;
  const std::string path = dir.File("a.db");
  Database db = Database::Create(path);
  BatchedTransaction batches(&db, 10);
  db.WriteCamera(MakeCamera());
  batches.Step();
  EXPECT_EQ(CountRows(path, "cameras"), 0);
  batches.Finish();
  EXPECT_EQ(CountRows(path, "cameras"), 1);
  batches.Finish();  // a second Finish is harmless
  EXPECT_THROW(batches.Step(), std::logic_error);
}

TEST(BatchedTransaction, RefusesABatchSizeBelowOne) {
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  EXPECT_THROW(BatchedTransaction(&db, 0), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
