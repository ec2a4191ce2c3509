// The block Cholesky factorization of a block-tridiagonal matrix and its solves.
#include "block_tridiagonal.hpp"

#include <stdexcept>

#include <Eigen/Cholesky>

namespace obsloc {

BlockTridiagonal::BlockTridiagonal(int blocks, int size) : size_(size), coupled_(size) {
  if (blocks < 1 || size < 1) throw std::invalid_argument("BlockTridiagonal: at least one block of one");
  diagonal_.assign(static_cast<std::size_t>(blocks), Eigen::MatrixXd::Zero(size, size));
  upper_.assign(static_cast<std::size_t>(blocks - 1), Eigen::MatrixXd::Zero(size, size));
}

void BlockTridiagonal::set_coupled_rows(int rows) {
  if (rows < 0 || rows > size_) throw std::invalid_argument("BlockTridiagonal: coupled rows out of the block");
  coupled_ = rows;
}

void BlockTridiagonal::set_zero() {
  for (auto& d : diagonal_) d.setZero();
  for (auto& u : upper_) u.setZero();
}

namespace {

// The factorization and solves on blocks of N x N (Eigen::Dynamic: any size), in place.
template <int N>
bool factorize_blocks(std::vector<Eigen::MatrixXd>& diagonal, std::vector<Eigen::MatrixXd>& upper, int n,
                      int t) {
  using Block = Eigen::Map<Eigen::Matrix<double, N, N>>;
  for (std::size_t s = 0; s < diagonal.size(); ++s) {
    Block d(diagonal[s].data(), n, n);
    if (s > 0 && t > 0) {
      // upper[s - 1] = L_{s-1}^-1 U_{s-1} = C_s^T (its last t rows); D_s -= C_s C_s^T
      // (lower triangle).
      auto c_t = Block(upper[s - 1].data(), n, n).bottomRows(t);
      Block(diagonal[s - 1].data(), n, n).bottomRightCorner(t, t).template triangularView<Eigen::Lower>().solveInPlace(c_t);
      d.template selfadjointView<Eigen::Lower>().rankUpdate(c_t.transpose(), -1.0);
    }
    Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, N, N>>, Eigen::Lower> llt(d);  // in place: D_s -> L_s
    if (llt.info() != Eigen::Success) return false;
  }
  return true;
}

template <int N>
void solve_blocks(const std::vector<Eigen::MatrixXd>& diagonal, const std::vector<Eigen::MatrixXd>& upper,
                  int n, int t, Eigen::VectorXd& b) {
  using Block = Eigen::Map<const Eigen::Matrix<double, N, N>>;
  using Segment = Eigen::Map<Eigen::Matrix<double, N, 1>>;
  const std::size_t blocks = diagonal.size();
  auto segment = [&](std::size_t s) { return Segment(b.data() + static_cast<Eigen::Index>(s) * n, n); };
  // L y = b: y_s = L_s^-1 (b_s - C_s y_{s-1}).
  for (std::size_t s = 0; s < blocks; ++s) {
    Segment y = segment(s);
    if (s > 0) y.noalias() -= Block(upper[s - 1].data(), n, n).bottomRows(t).transpose() * segment(s - 1).tail(t);
    Block(diagonal[s].data(), n, n).template triangularView<Eigen::Lower>().solveInPlace(y);
  }
  // L^T x = y: x_s = L_s^-T (y_s - C_{s+1}^T x_{s+1}).
  for (std::size_t s = blocks; s-- > 0;) {
    Segment x = segment(s);
    if (s + 1 < blocks) x.tail(t).noalias() -= Block(upper[s].data(), n, n).bottomRows(t) * segment(s + 1);
    Block(diagonal[s].data(), n, n).transpose().template triangularView<Eigen::Upper>().solveInPlace(x);
  }
}

}  // namespace

// Fixed-size blocks for the swarm NMPC's stages (4M - 2 for M = 3..8), any other size dynamic.
bool BlockTridiagonal::factorize() {
  switch (size_) {
    case 10: return factorize_blocks<10>(diagonal_, upper_, size_, coupled_);
    case 14: return factorize_blocks<14>(diagonal_, upper_, size_, coupled_);
    case 18: return factorize_blocks<18>(diagonal_, upper_, size_, coupled_);
    case 22: return factorize_blocks<22>(diagonal_, upper_, size_, coupled_);
    case 26: return factorize_blocks<26>(diagonal_, upper_, size_, coupled_);
    case 30: return factorize_blocks<30>(diagonal_, upper_, size_, coupled_);
    default: return factorize_blocks<Eigen::Dynamic>(diagonal_, upper_, size_, coupled_);
  }
}

void BlockTridiagonal::solve_in_place(Eigen::VectorXd& b) const {
  if (b.size() != static_cast<Eigen::Index>(diagonal_.size()) * size_) {
    throw std::invalid_argument("BlockTridiagonal: right-hand side of the wrong size");
  }
  switch (size_) {
    case 10: return solve_blocks<10>(diagonal_, upper_, size_, coupled_, b);
    case 14: return solve_blocks<14>(diagonal_, upper_, size_, coupled_, b);
    case 18: return solve_blocks<18>(diagonal_, upper_, size_, coupled_, b);
    case 22: return solve_blocks<22>(diagonal_, upper_, size_, coupled_, b);
    case 26: return solve_blocks<26>(diagonal_, upper_, size_, coupled_, b);
    case 30: return solve_blocks<30>(diagonal_, upper_, size_, coupled_, b);
    default: return solve_blocks<Eigen::Dynamic>(diagonal_, upper_, size_, coupled_, b);
  }
}

}  // namespace obsloc
