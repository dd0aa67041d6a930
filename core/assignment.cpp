#include "core/assignment.hpp"

#include <cmath>
#include <limits>

namespace metaroom {

namespace {

// The classic shortest-augmenting-path Hungarian algorithm for n <= m (rows <= columns), with row
// potentials u and column potentials v; p[j] is the row matched to column j (1-based, 0 = none).
std::vector<int> hungarian(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows());
  const int m = static_cast<int>(a.cols());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, inf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> col_of_row(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (p[j] != 0) col_of_row[p[j] - 1] = j - 1;
  }
  return col_of_row;
}

}  // namespace

AssignmentResult solve_assignment(const Eigen::MatrixXd& cost) {
  AssignmentResult result;
  const Eigen::Index rows = cost.rows();
  const Eigen::Index cols = cost.cols();
  result.col_of_row.assign(static_cast<std::size_t>(rows), -1);
  double max_finite = 0.0;
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) {
      const double c = cost(i, j);
      if (std::isnan(c) || c == -std::numeric_limits<double>::infinity()) {
        result.failure =
            "cost(" + std::to_string(i) + ", " + std::to_string(j) + ") is NaN or -infinity";
        return result;
      }
      if (std::isfinite(c)) max_finite = std::max(max_finite, std::abs(c));
    }
  }
  result.ok = true;
  if (rows == 0 || cols == 0) return result;

  // Forbidden entries become a penalty larger than any sum of finite costs, so that the solver
  // first maximises the number of allowed pairs; transposing makes rows <= columns. Padding with
  // penalty columns lets every row be matched (a row matched to padding or a forbidden entry is
  // reported as unassigned).
  const Eigen::Index n = std::min(rows, cols);
  const Eigen::Index big = std::max(rows, cols);
  const double penalty = (max_finite + 1.0) * static_cast<double>(n + 1) * 2.0;
  const bool transpose = rows > cols;
  Eigen::MatrixXd a(n, big);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < big; ++j) {
      const double c = transpose ? cost(j, i) : cost(i, j);
      a(i, j) = std::isfinite(c) ? c : penalty;
    }
  }
  const std::vector<int> match = hungarian(a);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int j = match[static_cast<std::size_t>(i)];
    if (j < 0) continue;
    const Eigen::Index r = transpose ? j : i;
    const Eigen::Index c = transpose ? i : j;
    if (!std::isfinite(cost(r, c))) continue;
    result.col_of_row[static_cast<std::size_t>(r)] = static_cast<int>(c);
    result.total_cost += cost(r, c);
  }
  return result;
}

}  // namespace metaroom
