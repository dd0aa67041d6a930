// Minimum-cost assignment: the Hungarian solver against brute force over every permutation.

#include "core/assignment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace {

using metaroom::solve_assignment;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Best (max assigned pairs, then min cost) over all injective row -> column-or-none maps.
struct Brute {
  int assigned = -1;
  double cost = 0.0;
};

void brute(const Eigen::MatrixXd& c, int row, std::vector<char>& used, int assigned, double cost,
           Brute& best) {
  if (row == c.rows()) {
    if (assigned > best.assigned || (assigned == best.assigned && cost < best.cost - 1e-12)) {
      best.assigned = assigned;
      best.cost = cost;
    }
    return;
  }
  brute(c, row + 1, used, assigned, cost, best);  // leave the row unassigned
  for (int j = 0; j < c.cols(); ++j) {
    if (used[static_cast<std::size_t>(j)] || !std::isfinite(c(row, j))) continue;
    used[static_cast<std::size_t>(j)] = 1;
    brute(c, row + 1, used, assigned + 1, cost + c(row, j), best);
    used[static_cast<std::size_t>(j)] = 0;
  }
}

TEST(Assignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> value(0.0, 10.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> size(1, 6);
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = size(rng), cols = size(rng);
    const double forbidden = trial % 3 == 0 ? 0.0 : 0.3;
    Eigen::MatrixXd c(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) c(i, j) = unit(rng) < forbidden ? kInf : value(rng);
    const auto got = solve_assignment(c);
    ASSERT_TRUE(got.ok) << got.failure;
    Brute best;
    std::vector<char> used(static_cast<std::size_t>(cols), 0);
    brute(c, 0, used, 0, 0.0, best);

    // The solution is a valid injective map over allowed entries, and its cost is what it says.
    std::vector<char> taken(static_cast<std::size_t>(cols), 0);
    int assigned = 0;
    double cost = 0.0;
    for (int i = 0; i < rows; ++i) {
      const int j = got.col_of_row[static_cast<std::size_t>(i)];
      if (j < 0) continue;
      ASSERT_LT(j, cols);
      ASSERT_FALSE(taken[static_cast<std::size_t>(j)]) << "column used twice";
      taken[static_cast<std::size_t>(j)] = 1;
      ASSERT_TRUE(std::isfinite(c(i, j)));
      ++assigned;
      cost += c(i, j);
    }
    EXPECT_EQ(assigned, best.assigned) << "trial " << trial;
    EXPECT_NEAR(cost, best.cost, 1e-9) << "trial " << trial;
    EXPECT_NEAR(got.total_cost, cost, 1e-9);
  }
}

TEST(Assignment, BeatsGreedyWhereGreedyIsWrong) {
  // Greedy takes (0,0)=1 and then must pay (1,1)=10; the optimum is 2 + 2.
  Eigen::MatrixXd c(2, 2);
  c << 1, 2, 2, 10;
  const auto got = solve_assignment(c);
  ASSERT_TRUE(got.ok);
  EXPECT_EQ(got.col_of_row, (std::vector<int>{1, 0}));
  EXPECT_DOUBLE_EQ(got.total_cost, 4.0);
}

TEST(Assignment, EmptyAndAllForbiddenMatricesAssignNothing) {
  const auto empty = solve_assignment(Eigen::MatrixXd(0, 3));
  EXPECT_TRUE(empty.ok);
  EXPECT_TRUE(empty.col_of_row.empty());
  const auto none = solve_assignment(Eigen::MatrixXd::Constant(2, 3, kInf));
  EXPECT_TRUE(none.ok);
  EXPECT_EQ(none.col_of_row, (std::vector<int>{-1, -1}));
  EXPECT_EQ(none.total_cost, 0.0);
}

TEST(Assignment, NanOrMinusInfinityIsAClearError) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Ones(2, 2);
  c(1, 0) = std::nan("");
  const auto got = solve_assignment(c);
  EXPECT_FALSE(got.ok);
  EXPECT_NE(got.failure.find("cost(1, 0)"), std::string::npos) << got.failure;
  c(1, 0) = -kInf;
  EXPECT_FALSE(solve_assignment(c).ok);
}

}  // namespace
