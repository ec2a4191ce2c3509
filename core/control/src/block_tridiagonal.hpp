// A symmetric block-tridiagonal matrix of S square blocks of size n, and its Cholesky
// factorization in place: H = tridiag(U_{s-1}^T, D_s, U_s), D_s (n x n, only its lower
// triangle read) on the diagonal, U_s (n x n) coupling block s to block s + 1. Factoring
// costs S (n^3 / 3 + 3 n^3 / 2) flops and no fill outside the blocks:
//   L_0 L_0^T = D_0;  C_s = U_{s-1}^T L_{s-1}^-T,  L_s L_s^T = D_s - C_s C_s^T.
// Where U_s is zero but in its last t rows, so is C_{s+1}^T = L_s^-1 U_s (L_s lower
// triangular), and only L_s's last t x t block enters it.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace obsloc {

class BlockTridiagonal {
 public:
  BlockTridiagonal(int blocks, int size);

  int blocks() const { return static_cast<int>(diagonal_.size()); }
  int size() const { return size_; }
  Eigen::MatrixXd& diagonal(int s) { return diagonal_[static_cast<std::size_t>(s)]; }
  // U_s: rows of block s, columns of block s + 1 (s < blocks() - 1).
  Eigen::MatrixXd& upper(int s) { return upper_[static_cast<std::size_t>(s)]; }
  void set_zero();
  // The couplings U_s are zero but in their last `rows` rows (all by default): the factor
  // then works on those rows only (n^2 rows instead of n^3 flops for C_s and its update).
  void set_coupled_rows(int rows);
  int coupled_rows() const { return coupled_; }

  // Overwrites the blocks with the factor (D_s -> L_s, U_s -> C_{s+1}^T); false if H is not
  // positive definite (the blocks are then garbage).
  bool factorize();
  // Solves H x = b in place with the factor.
  void solve_in_place(Eigen::VectorXd& b) const;

 private:
  int size_;
  int coupled_;
  std::vector<Eigen::MatrixXd> diagonal_, upper_;
};

}  // namespace obsloc
