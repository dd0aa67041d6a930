#pragma once
// Minimum-cost assignment of rows to columns (the Hungarian method with potentials, O(n^2 m)).
// Used by re-identification to match one observation's clusters to tracks globally rather than
// greedily. Pure: Eigen and std only.

#include <Eigen/Core>

#include <string>
#include <vector>

namespace metaroom {

struct AssignmentResult {
  bool ok = false;              ///< false when the matrix is malformed (see `failure`)
  std::string failure;          ///< why not ok
  std::vector<int> col_of_row;  ///< column assigned to each row, -1 when the row is unassigned
  double total_cost = 0.0;      ///< sum of the assigned (finite) costs
};

/// Assigns each row to a distinct column minimising the total cost. Entries that are +infinity
/// are forbidden: a row whose only options are forbidden stays unassigned (-1) and adds nothing.
/// When there are more rows than columns some rows stay unassigned. NaN or -infinity entries are
/// rejected (ok = false). Among assignments, the number of assigned rows is maximised first, then
/// the cost is minimised.
AssignmentResult solve_assignment(const Eigen::MatrixXd& cost);

}  // namespace metaroom
