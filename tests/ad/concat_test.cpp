#include "ad/concat.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/ad/expect_vjp.h"

namespace surfsup::ad {
namespace {

using test::as_mat;
using test::flat;

constexpr Index kRows = 4, kA = 2, kB = 3, kC = 1, kTotal = kA + kB + kC;

struct Parts {
  ParamBuffer<double> at;
  Index a, b, c;
  Parts() : a(at.add("a", kRows, kA)), b(at.add("b", kRows, kB)), c(at.add("c", kRows, kC)) {
    std::mt19937_64 rng(9);
    test::fill_random(at, rng);
  }
};

TEST(Concat, ForwardPlacesPartsSideBySide) {
  const Parts p;
  Mat<double> y(kRows, kTotal);
  concat_forward<double>({p.at.view(p.a), p.at.view(p.b), p.at.view(p.c)}, y);
  EXPECT_EQ(y.leftCols(kA), p.at.view(p.a));
  EXPECT_EQ(y.middleCols(kA, kB), p.at.view(p.b));
  EXPECT_EQ(y.rightCols(kC), p.at.view(p.c));
}

TEST(Concat, GradientsMatchFiniteDifferences) {
  const Parts p;
  const auto vjp = [&](const ParamBuffer<double>&, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
    concat_vjp<double>(as_mat(dy, kRows, kTotal), {g.view(p.a), g.view(p.b), g.view(p.c)});
  };
  test::expect_vjp_matches_fd(
      p.at,
      [&](const ParamBuffer<double>& q) {
        Mat<double> y(kRows, kTotal);
        concat_forward<double>({q.view(p.a), q.view(p.b), q.view(p.c)}, y);
        return flat(y);
      },
      vjp);
  test::expect_vjp_adds(p.at, kRows * kTotal, vjp);
}

TEST(Split, InvertsConcat) {
  const Parts p;
  Mat<double> y(kRows, kTotal);
  concat_forward<double>({p.at.view(p.a), p.at.view(p.b), p.at.view(p.c)}, y);
  ParamBuffer<double> back = p.at.zeros_like();
  split_forward<double>(y, {back.view(p.a), back.view(p.b), back.view(p.c)});
  EXPECT_EQ(back.values(), p.at.values());
}

TEST(Split, GradientMatchesFiniteDifferences) {
  ParamBuffer<double> at;
  const Index x = at.add("x", kRows, kTotal);
  std::mt19937_64 rng(10);
  test::fill_random(at, rng);
  // Output: the flattened parts [a; b; c], each row-major.
  const auto f = [&](const ParamBuffer<double>& q) {
    Mat<double> a(kRows, kA), b(kRows, kB), c(kRows, kC);
    split_forward<double>(q.view(x), {a, b, c});
    Eigen::VectorXd out(kRows * kTotal);
    out << flat(a), flat(b), flat(c);
    return out;
  };
  const auto vjp = [&](const ParamBuffer<double>&, const Eigen::VectorXd& dy, ParamBuffer<double>& g) {
    using ConstMap = Eigen::Map<const Mat<double>>;
    split_vjp<double>({ConstMap(dy.data(), kRows, kA), ConstMap(dy.data() + kRows * kA, kRows, kB),
                       ConstMap(dy.data() + kRows * (kA + kB), kRows, kC)},
                      g.view(x));
  };
  test::expect_vjp_matches_fd(at, f, vjp);
  test::expect_vjp_adds(at, kRows * kTotal, vjp);
}

TEST(Concat, RejectsPartsThatDoNotTileTheOutput) {
  const Parts p;
  Mat<double> too_wide(kRows, kTotal + 1);
  EXPECT_THROW(concat_forward<double>({p.at.view(p.a), p.at.view(p.b), p.at.view(p.c)}, too_wide), Error);
  Mat<double> y(kRows + 1, kA + kB);
  EXPECT_THROW(concat_forward<double>({p.at.view(p.a), p.at.view(p.b)}, y), Error);
}

}  // namespace
}  // namespace surfsup::ad
