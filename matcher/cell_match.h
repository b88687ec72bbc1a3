// One coarse match of neighbourhood consensus, the interface between the NC (torch) and the merge (plain arrays).
#pragma once

namespace superncn {

// A cell of A, its best cell of B, and the softmax score.
struct CellMatch {
  int a_row, a_col, b_row, b_col;
  float score;
};

}  // namespace superncn
