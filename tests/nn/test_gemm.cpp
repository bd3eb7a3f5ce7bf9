// The layers' float products against a float64 reference, on the shapes the kernel tiles
// unevenly: every size around the 32-row and 12-column tile edges, the dispatch thresholds, and
// depths that are not a multiple of the 16 x 16 transpose.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "bcpo/nn/gemm.hpp"
#include "bcpo/rng.hpp"
#include "gemm_internal.hpp"

namespace fast_gemm = bcpo::nn::fast_gemm;
using MatrixF = fast_gemm::FloatMatrix;
using MatrixD = Eigen::MatrixXd;

namespace {

MatrixF random_matrix(Eigen::Index rows, Eigen::Index cols, bcpo::Rng& rng) {
  MatrixF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

// Float products over `depth` terms of unit normals: an error budget of a few ulps per term.
double tolerance(Eigen::Index depth) {
  return 2e-6 * static_cast<double>(depth) + 1e-5;
}

double max_difference(const Eigen::Ref<const MatrixF>& got, const MatrixD& expected) {
  REQUIRE(got.rows() == expected.rows());
  REQUIRE(got.cols() == expected.cols());
  return (got.cast<double>() - expected).cwiseAbs().maxCoeff();
}

struct Shape {
  Eigen::Index rows, depth, cols;
};

std::vector<Shape> shapes() {
  std::vector<Shape> out;
  for (Eigen::Index rows : {1, 7, 8, 12, 16, 17, 31, 32, 33, 47, 64, 100})
    for (Eigen::Index depth : {1, 8, 15, 16, 17, 23, 40})
      for (Eigen::Index cols : {1, 7, 8, 11, 12, 13, 25, 37})
        out.push_back({rows, depth, cols});
  out.push_back({256, 256, 128});  // the agents' hidden layers
  out.push_back({256, 23, 128});   // a critic's first layer (17 + 6 inputs)
  out.push_back({12, 256, 128});   // the actor's head
  return out;
}

}  // namespace

TEST_CASE("fast float products match a float64 reference on every tile edge", "[nn][gemm]") {
  bcpo::Rng rng(42);
  for (const auto& s : shapes()) {
    INFO("rows " << s.rows << ", depth " << s.depth << ", cols " << s.cols);
    // y = w x
    const MatrixF w = random_matrix(s.rows, s.depth, rng);
    const MatrixF x = random_matrix(s.depth, s.cols, rng);
    MatrixF y = MatrixF::Constant(s.rows, s.cols, 99.0f);  // overwritten, not added to
    fast_gemm::multiply(w, x, y);
    CHECK(max_difference(y, w.cast<double>() * x.cast<double>()) < tolerance(s.depth));

    // sum += g x^T, keeping what sum held
    const MatrixF g = random_matrix(s.rows, s.cols, rng);
    const MatrixF x2 = random_matrix(s.depth, s.cols, rng);
    MatrixF sum = random_matrix(s.rows, s.depth, rng);
    const MatrixD expected_sum =
        sum.cast<double>() + g.cast<double>() * x2.cast<double>().transpose();
    fast_gemm::add_multiply_transposed_rhs(g, x2, sum);
    CHECK(max_difference(sum, expected_sum) < tolerance(s.cols));

    // y = w^T g
    const MatrixF g2 = random_matrix(s.rows, s.cols, rng);
    MatrixF y2 = MatrixF::Constant(s.depth, s.cols, 99.0f);
    fast_gemm::multiply_transposed_lhs(w, g2, y2);
    CHECK(max_difference(y2, w.cast<double>().transpose() * g2.cast<double>()) < tolerance(s.rows));
  }
}

TEST_CASE("fast float products write into blocks of leading columns", "[nn][gemm]") {
  bcpo::Rng rng(5);
  const MatrixF w = random_matrix(40, 30, rng);
  const MatrixF x = random_matrix(30, 50, rng);
  MatrixF buffer = MatrixF::Constant(40, 64, 7.0f);
  fast_gemm::multiply(w, x.leftCols(20), buffer.leftCols(20));
  CHECK(max_difference(buffer.leftCols(20), w.cast<double>() * x.leftCols(20).cast<double>()) <
        tolerance(30));
  CHECK((buffer.rightCols(44).array() == 7.0f).all());  // the rest of the buffer is untouched
}

TEST_CASE("fast float products refuse an output of the wrong shape", "[nn][gemm]") {
  const MatrixF w = MatrixF::Ones(16, 16);
  const MatrixF x = MatrixF::Ones(16, 16);
  MatrixF y(16, 15);
  CHECK_THROWS_WITH(fast_gemm::multiply(w, x, y),
                    Catch::Contains("the output of w x is 16x15, the product is 16x16"));
  CHECK_THROWS_WITH(fast_gemm::add_multiply_transposed_rhs(w, x, y),
                    Catch::Contains("g x^T is 16x15"));
  CHECK_THROWS_WITH(fast_gemm::multiply_transposed_lhs(w, x, y), Catch::Contains("w^T g is 16x15"));
}

// The core exports -march=native with its targets: a test built beside it must see the same
// instruction set, else the products above ran on Eigen and checked nothing of the kernel.
TEST_CASE("the kernel is built where the instruction set allows", "[nn][gemm]") {
#if defined(__AVX512F__)
  CHECK(fast_gemm::available());
#else
  CHECK_FALSE(fast_gemm::available());
#endif
}

// The promise the layers' two-thread split rests on (gemm.hpp, uses_kernel): a block of columns,
// or of 8 or more rows, of a product the kernel takes is the same bits as that part of the whole.
TEST_CASE("fast float products give the same bits in blocks as whole", "[nn][gemm]") {
  bcpo::Rng rng(11);
  int kernel_cases = 0;
  for (Eigen::Index rows : {2, 3, 7, 8, 33, 64})
    for (Eigen::Index depth : {1, 4, 17, 64})
      for (Eigen::Index cols : {16, 37, 100}) {
        INFO("rows " << rows << ", depth " << depth << ", cols " << cols);
        const MatrixF w = random_matrix(rows, depth, rng);
        const MatrixF x = random_matrix(depth, cols, rng);
        const MatrixF g = random_matrix(rows, cols, rng);
        const MatrixF start = random_matrix(rows, depth, rng);
        MatrixF y(rows, cols), y_blocks(rows, cols), back(depth, cols), back_blocks(depth, cols);
        fast_gemm::multiply(w, x, y);
        fast_gemm::multiply_transposed_lhs(w, g, back);
        const Eigen::Index half = 16 * std::max<Eigen::Index>(1, cols / 32);
        for (const auto& [begin, count] :
             {std::pair{Eigen::Index{0}, half}, std::pair{half, cols - half}}) {
          if (count == 0)
            continue;
          fast_gemm::multiply(w, x.middleCols(begin, count), y_blocks.middleCols(begin, count));
          fast_gemm::multiply_transposed_lhs(w, g.middleCols(begin, count),
                                             back_blocks.middleCols(begin, count));
        }
        // Only what the kernel computes carries the promise: Eigen's products (single output
        // rows or columns, tiny products, builds without AVX-512) may round a block's columns
        // differently, as a CI machine's Eigen did for a 1 x 37 w^T g.
        const auto kernel_takes = [&](Eigen::Index out_rows, Eigen::Index inner) {
          return fast_gemm::uses_kernel(out_rows, cols, inner) &&
                 fast_gemm::uses_kernel(out_rows, half, inner) &&
                 (cols == half || fast_gemm::uses_kernel(out_rows, cols - half, inner));
        };
        if (kernel_takes(rows, depth)) {
          ++kernel_cases;
          CHECK((y.array() == y_blocks.array()).all());
        }
        if (kernel_takes(depth, rows)) {
          ++kernel_cases;
          CHECK((back.array() == back_blocks.array()).all());
        }
        if (rows >= 16 && fast_gemm::uses_kernel(rows, depth, cols) &&
            fast_gemm::uses_kernel(rows / 2, depth, cols) &&
            fast_gemm::uses_kernel(rows - rows / 2, depth, cols)) {
          // dW += g x^T by blocks of 8 or more rows
          MatrixF sum = start, sum_blocks = start;
          fast_gemm::add_multiply_transposed_rhs(g, x, sum);
          const Eigen::Index top = rows / 2;
          fast_gemm::add_multiply_transposed_rhs(g.topRows(top), x, sum_blocks.topRows(top));
          fast_gemm::add_multiply_transposed_rhs(g.bottomRows(rows - top), x,
                                                 sum_blocks.bottomRows(rows - top));
          CHECK((sum.array() == sum_blocks.array()).all());
        }
      }
  // On an AVX-512 build most of the shapes above are the kernel's: the check must not pass empty.
  if (fast_gemm::available())
    CHECK(kernel_cases >= 40);
}

// With fewer than 8 rows, dW += g x^T runs transposed on the tiles: each element must be the
// same FMA chain as the direct path computes it, so the rows of a few-row product equal those
// rows of a product with more.
TEST_CASE("a few-row weight gradient equals those rows of a taller one", "[nn][gemm]") {
  bcpo::Rng rng(12);
  for (Eigen::Index rows : {2, 5, 7})
    for (Eigen::Index batch : {9, 100}) {
      INFO("rows " << rows << ", batch " << batch);
      const MatrixF g_tall = random_matrix(40, batch, rng);
      const MatrixF x = random_matrix(64, batch, rng);
      MatrixF sum_tall = random_matrix(40, 64, rng);
      MatrixF sum_few = sum_tall.topRows(rows);
      // Without AVX-512 these are Eigen's products, which promise nothing of the kind.
      REQUIRE(fast_gemm::uses_kernel(rows, 64, batch) == fast_gemm::available());
      if (!fast_gemm::available())
        continue;
      fast_gemm::add_multiply_transposed_rhs(g_tall, x, sum_tall);
      fast_gemm::add_multiply_transposed_rhs(g_tall.topRows(rows), x, sum_few);
      CHECK((sum_few.array() == sum_tall.topRows(rows).array()).all());
    }
}

// The fused forward pass must be the bits of the product followed by Eigen's bias and ReLU, the
// two steps Linear took before: NaN and zeros of either sign pass through as Eigen passes them.
TEST_CASE("the fused bias and ReLU give the bits of the separate steps", "[nn][gemm]") {
  bcpo::Rng rng(13);
  for (Eigen::Index rows : {1, 2, 7, 8, 33, 64})
    for (Eigen::Index cols : {1, 2, 9, 100})
      for (bool relu : {false, true}) {
        INFO("rows " << rows << ", cols " << cols << ", relu " << relu);
        const MatrixF w = random_matrix(rows, 17, rng);
        MatrixF x = random_matrix(17, cols, rng);
        MatrixF bias = random_matrix(rows, 1, rng);
        x(0, 0) = std::numeric_limits<float>::quiet_NaN();  // a NaN column
        bias(0, 0) = -0.0f;
        if (cols > 1)
          x.col(1).setZero();  // +0 products: -0 + (+0) and the bias alone
        MatrixF expected(rows, cols), fused(rows, cols);
        fast_gemm::multiply(w, x, expected);
        expected.colwise() += bias.col(0);
        if (relu)
          expected = expected.array().max(0.0f).matrix();
        fast_gemm::multiply_add_bias(w, x, bias, relu, fused);
        CHECK(std::memcmp(fused.data(), expected.data(), sizeof(float) * expected.size()) == 0);
      }
  MatrixF y(4, 3);
  CHECK_THROWS_WITH(fast_gemm::multiply_add_bias(MatrixF::Ones(4, 2), MatrixF::Ones(2, 3),
                                                 MatrixF::Ones(3, 1), false, y),
                    Catch::Contains("the bias of w x + b is 3x1, the product has 4 rows"));
}

namespace {
// What each path of the kernel promises to compute, written out in scalars (gemm.cpp): the tiles
// and the narrow-depth path, one FMA chain over the depth from +0; the dot products of fewer than
// 8 rows, 16 lane chains (lane l over k = l, l + 16, ..., +0 past the depth) summed as
// _mm512_reduce_add_ps sums them (l with l + 8, then l + 4, l + 2, l + 1), plus +0 for one row.
float chain_sum(const MatrixF& a, Eigen::Index i, const MatrixF& b, Eigen::Index j) {
  float acc = 0.0f;
  for (Eigen::Index k = 0; k < a.cols(); ++k)
    acc = std::fma(a(i, k), b(k, j), acc);
  return acc;
}

float lane_tree_sum(const MatrixF& a, Eigen::Index i, const MatrixF& b, Eigen::Index j) {
  float lanes[16] = {};
  for (Eigen::Index k0 = 0; k0 < a.cols(); k0 += 16)
    for (int l = 0; l < 16; ++l) {
      const Eigen::Index k = k0 + l;
      lanes[l] = k < a.cols() ? std::fma(a(i, k), b(k, j), lanes[l]) : lanes[l] + 0.0f;
    }
  for (int width = 8; width >= 1; width /= 2)
    for (int l = 0; l < width; ++l)
      lanes[l] = lanes[l + width] + lanes[l];
  return a.rows() == 1 ? lanes[0] + 0.0f : lanes[0];
}

// a b on the kernel's path for its shape (rows of a >= 8: tiles; fewer: dot products).
MatrixF expected_product(const MatrixF& a, const MatrixF& b) {
  MatrixF out(a.rows(), b.cols());
  for (Eigen::Index j = 0; j < b.cols(); ++j)
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      out(i, j) = a.rows() >= 8 ? chain_sum(a, i, b, j) : lane_tree_sum(a, i, b, j);
  return out;
}

bool same_bits(const MatrixF& got, const MatrixF& expected) {
  return got.rows() == expected.rows() && got.cols() == expected.cols() &&
         std::memcmp(got.data(), expected.data(), sizeof(float) * expected.size()) == 0;
}
}  // namespace

// The bit-level contract of every path: what the layers' split across threads and the
// bit-identity of runs across builds rest on. One-row products with a depth of whole vectors
// take the dot products and must also equal Eigen's product (which took them before) bit for bit.
TEST_CASE("every path of the kernel computes its documented arithmetic, bit for bit",
          "[nn][gemm]") {
  if (!fast_gemm::available())
    return;  // Eigen's products throughout: nothing of the kernel to check
  bcpo::Rng rng(21);
  int one_row_cases = 0;
  for (Eigen::Index rows : {1, 2, 3, 4, 5, 7, 8, 9, 33, 64, 65, 100})
    for (Eigen::Index depth : {1, 2, 3, 4, 5, 16, 17, 32, 64})
      for (Eigen::Index cols : {8, 9, 16, 17, 100}) {
        INFO("rows " << rows << ", depth " << depth << ", cols " << cols);
        const bool one_row_kernel = depth % 16 == 0;  // one row: else Eigen's, not checked here
        const MatrixF w = random_matrix(rows, depth, rng);
        const MatrixF x = random_matrix(depth, cols, rng);
        const MatrixF bias = random_matrix(rows, 1, rng);
        MatrixF y(rows, cols), fused(rows, cols);
        fast_gemm::multiply(w, x, y);
        fast_gemm::multiply_add_bias(w, x, bias, true, fused);
        MatrixF expected = expected_product(w, x);
        MatrixF expected_fused = expected;
        for (Eigen::Index j = 0; j < cols; ++j)
          for (Eigen::Index i = 0; i < rows; ++i) {
            const float value = expected(i, j) + bias(i, 0);
            expected_fused(i, j) = value < 0.0f ? 0.0f : value;
          }
        // y = w^T g: the rows of its output are the columns of w
        const MatrixF g = random_matrix(rows, cols, rng);
        MatrixF back(depth, cols);
        fast_gemm::multiply_transposed_lhs(w, g, back);
        const MatrixF w_t = w.transpose();
        if (rows > 1 || one_row_kernel) {
          CHECK(same_bits(y, expected));
          CHECK(same_bits(fused, expected_fused));
        }
        if (depth > 1 || rows % 16 == 0)
          CHECK(same_bits(back, expected_product(w_t, g)));
        if (rows == 1 && one_row_kernel) {
          ++one_row_cases;
          MatrixF eigen = w * x;
          CHECK(same_bits(y, eigen));
          eigen.colwise() += bias.col(0);
          eigen = eigen.array().max(0.0f).matrix();
          CHECK(same_bits(fused, eigen));
        }
      }
  CHECK(one_row_cases >= 10);
}

// A layer's input gradient through the ReLU below, selected as the kernel stores it: the bits of
// the product followed by the select, NaN and zeros of either sign included, on every path.
TEST_CASE("w^T g through a ReLU below gives the bits of the product, then the select",
          "[nn][gemm]") {
  bcpo::Rng rng(23);
  for (Eigen::Index rows : {1, 2, 8, 33, 64})         // the layer's outputs: the depth of w^T g
    for (Eigen::Index inputs : {1, 4, 7, 8, 33, 64})  // the rows of w^T g
      for (Eigen::Index cols : {1, 9, 100}) {
        INFO("w " << rows << "x" << inputs << ", cols " << cols);
        const MatrixF w = random_matrix(rows, inputs, rng);
        MatrixF g = random_matrix(rows, cols, rng);
        MatrixF positive = random_matrix(inputs, cols, rng);
        positive(0, 0) = std::numeric_limits<float>::quiet_NaN();  // selects +0, as > 0 is false
        positive(inputs - 1, cols - 1) = -0.0f;
        if (cols > 1)
          g.col(1).setZero();  // products of +0 and -0 where selected
        MatrixF expected(inputs, cols), fused = MatrixF::Constant(inputs, cols, 99.0f);
        fast_gemm::multiply_transposed_lhs(w, g, expected);
        expected = (positive.array() > 0.0f).select(expected, 0.0f);
        bcpo::nn::fast_gemm::multiply_transposed_lhs_where_positive(w, g, positive, fused);
        CHECK(std::memcmp(fused.data(), expected.data(), sizeof(float) * expected.size()) == 0);
        // The same columns named out of a wider batch, in reverse order.
        MatrixF batch = random_matrix(inputs, cols + 3, rng);
        std::vector<Eigen::Index> columns(static_cast<std::size_t>(cols));
        for (Eigen::Index j = 0; j < cols; ++j) {
          columns[static_cast<std::size_t>(j)] = cols + 2 - j;
          batch.col(cols + 2 - j) = positive.col(j);
        }
        MatrixF by_columns = MatrixF::Constant(inputs, cols, 99.0f);
        bcpo::nn::fast_gemm::multiply_transposed_lhs_where_positive(w, g, batch, by_columns,
                                                                    columns);
        CHECK(std::memcmp(by_columns.data(), expected.data(), sizeof(float) * expected.size()) ==
              0);
      }
  MatrixF y(4, 3);
  CHECK_THROWS_WITH(bcpo::nn::fast_gemm::multiply_transposed_lhs_where_positive(
                        MatrixF::Ones(2, 4), MatrixF::Ones(2, 3), MatrixF::Ones(4, 2), y),
                    Catch::Contains("the ReLU output selecting w^T g is 4x2, the product is 4x3"));
  const std::vector<Eigen::Index> past_the_end{0, 1, 2};
  CHECK_THROWS_WITH(
      bcpo::nn::fast_gemm::multiply_transposed_lhs_where_positive(
          MatrixF::Ones(2, 4), MatrixF::Ones(2, 3), MatrixF::Ones(4, 2), y, past_the_end),
      Catch::Contains("column 2 of a 2-column ReLU output"));
}

// An empty product (no depth) is zeros, then the store's step: the bias, or what the sum held.
TEST_CASE("fast float products over no depth write the store's step alone", "[nn][gemm]") {
  for (Eigen::Index rows : {1, 2, 8, 64})
    for (Eigen::Index cols : {1, 9, 100}) {
      INFO("rows " << rows << ", cols " << cols);
      const MatrixF w(rows, 0), x(0, cols);
      MatrixF y = MatrixF::Constant(rows, cols, 99.0f);
      fast_gemm::multiply(w, x, y);
      CHECK((y.array() == 0.0f).all());
      const MatrixF bias = MatrixF::Constant(rows, 1, -2.5f);
      fast_gemm::multiply_add_bias(w, x, bias, false, y);
      CHECK((y.array() == -2.5f).all());
      fast_gemm::multiply_add_bias(w, x, bias, true, y);
      CHECK((y.array() == 0.0f).all());
      MatrixF sum = MatrixF::Constant(rows, cols, 3.0f);
      fast_gemm::add_multiply_transposed_rhs(MatrixF(rows, 0), MatrixF(cols, 0), sum);
      CHECK((sum.array() == 3.0f).all());
    }
}
