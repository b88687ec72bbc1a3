#include "colmap_db/batched_transaction.h"

#include <stdexcept>

namespace superncn {

BatchedTransaction::BatchedTransaction(Database* database, int batch_size)
    : database_(database), batch_size_(batch_size) {
  if (batch_size < 1) throw std::invalid_argument("batch size must be >= 1, got " + std::to_string(batch_size));
  transaction_ = std::make_unique<Database::Transaction>(database_);
}

void BatchedTransaction::Step() {
  if (!transaction_) throw std::logic_error("BatchedTransaction::Step after Finish");
  if (++in_batch_ < batch_size_) return;
  transaction_->Commit();
  in_batch_ = 0;
  transaction_ = std::make_unique<Database::Transaction>(database_);
}

void BatchedTransaction::Finish() {
  if (!transaction_) return;
  transaction_->Commit();
  transaction_.reset();
}

}  // namespace superncn
