// Groups database writes into committed batches: an interrupted run leaves only whole batches.
#pragma once

#include <memory>

#include "colmap_db/database.h"

namespace superncn {

// Call Step() after each unit of work (an image, a pair); every `batch_size` units the open transaction is committed
// and a new one begins. Finish() commits the last partial batch. Destroying it without Finish() rolls the open
// batch back. Not thread-safe.
class BatchedTransaction {
 public:
  BatchedTransaction(Database* database, int batch_size);
  void Step();
  void Finish();

 private:
  Database* database_;
  int batch_size_;
  int in_batch_ = 0;
  std::unique_ptr<Database::Transaction> transaction_;
};

}  // namespace superncn
