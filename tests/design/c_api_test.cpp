// The C API from C++: problems from TOML strings, errors as statuses with messages naming the key,
// evaluate with and without a gradient, set_design checks, null handles.
#include <cmath>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "design/run.h"
#include "design/surfsup.h"
#include "model/checkpoint.h"
#include "tests/design/problem_text.h"
#include "tests/design/tiny_model.h"

namespace surfsup::design {
namespace {

class CApi : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = std::filesystem::temp_directory_path() / fmt::format("surfsup_capi_model_{}.h5", ::getpid());
    model::save_checkpoint(path_, test::tiny_model<float>());
    ASSERT_EQ(surfsup_model_load(path_.c_str(), &model_), SURFSUP_OK) << surfsup_last_error();
  }
  void TearDown() override {
    surfsup_model_free(model_);
    std::filesystem::remove(path_);
  }
  std::string text() const {
    std::string t = test::base_problem();
    t = test::edit(t, "steps = 10", "steps = 4");
    return test::edit(t, "min = [0.4, 0.4, 0.7]\nmax = [0.6, 0.6, 0.8]", "min = [0.42, 0.42, 0.3]\nmax = [0.58, 0.58, 0.45]");
  }
  std::filesystem::path path_;
  surfsup_model* model_ = nullptr;
};

TEST_F(CApi, ProblemFromStringEvaluates) {
  surfsup_problem* p = nullptr;
  ASSERT_EQ(surfsup_problem_load_string(text().c_str(), "inline.toml", model_, &p), SURFSUP_OK) << surfsup_last_error();
  ASSERT_EQ(surfsup_problem_dim(p), 2);
  const char* name = nullptr;
  double start = 0, lo = 0, hi = 0;
  ASSERT_EQ(surfsup_problem_parameter(p, 1, &name, &start, &lo, &hi), SURFSUP_OK);
  EXPECT_STREQ(name, "r2");
  EXPECT_DOUBLE_EQ(lo, 0.02);
  double theta[2], J = 0, J2 = 0, grad[2];
  ASSERT_EQ(surfsup_problem_current_design(p, theta), SURFSUP_OK);
  EXPECT_DOUBLE_EQ(theta[0], 0.12);
  ASSERT_EQ(surfsup_problem_evaluate(p, theta, &J, grad), SURFSUP_OK) << surfsup_last_error();
  ASSERT_EQ(surfsup_problem_evaluate(p, theta, &J2, nullptr), SURFSUP_OK);
  EXPECT_TRUE(std::isfinite(J));
  EXPECT_DOUBLE_EQ(J, J2);
  // A design that is not a funnel (r2 > r1) fails as an evaluation, with a message.
  const double bad[2] = {0.1, 0.15};
  EXPECT_EQ(surfsup_problem_evaluate(p, bad, &J, nullptr), SURFSUP_EVALUATION_FAILED);
  EXPECT_TRUE(std::isnan(J));
  EXPECT_NE(std::string(surfsup_last_error()).find("invalid_shape"), std::string::npos) << surfsup_last_error();
  // set_design checks bounds, linear constraints and the shape.
  EXPECT_EQ(surfsup_problem_set_design(p, bad), SURFSUP_INPUT_ERROR);
  const double good[2] = {0.2, 0.1};
  EXPECT_EQ(surfsup_problem_set_design(p, good), SURFSUP_OK);
  ASSERT_EQ(surfsup_problem_current_design(p, theta), SURFSUP_OK);
  EXPECT_DOUBLE_EQ(theta[1], 0.1);
  surfsup_problem_free(p);
}

TEST_F(CApi, ErrorsAreStatusesWithMessages) {
  surfsup_problem* p = nullptr;
  const std::string bad = test::edit(text(), "sigma = 0.1", "sigma = -0.1");
  EXPECT_EQ(surfsup_problem_load_string(bad.c_str(), "inline.toml", model_, &p), SURFSUP_INPUT_ERROR);
  EXPECT_EQ(p, nullptr);
  const std::string msg = surfsup_last_error();
  EXPECT_NE(msg.find("inline.toml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("objective.terms[0].sigma"), std::string::npos) << msg;
  // Scene and model must match (the tiny model's radius is 0.025 m).
  const std::string mismatch = test::edit(text(), "particle_radius = 0.025", "particle_radius = 0.02");
  EXPECT_EQ(surfsup_problem_load_string(mismatch.c_str(), "inline.toml", model_, &p), SURFSUP_INPUT_ERROR);
  EXPECT_NE(std::string(surfsup_last_error()).find("scene.particle_radius"), std::string::npos) << surfsup_last_error();
  EXPECT_EQ(surfsup_problem_load_file("/nonexistent.toml", model_, &p), SURFSUP_INPUT_ERROR);
  EXPECT_EQ(surfsup_problem_load_string(nullptr, nullptr, model_, &p), SURFSUP_INVALID_ARGUMENT);
  EXPECT_EQ(surfsup_problem_dim(nullptr), -1);
  surfsup_model* m = nullptr;
  EXPECT_EQ(surfsup_model_load("/nonexistent.h5", &m), SURFSUP_INPUT_ERROR);
  EXPECT_EQ(m, nullptr);
  EXPECT_NE(std::string(surfsup_last_error()).find("nonexistent.h5"), std::string::npos) << surfsup_last_error();
}

// A C++ host whose progress callback throws: optimize ends as a failed run (a status, the
// exception's message), the evaluations before the throw recorded, and the handle still usable.
TEST_F(CApi, ACallbackThatThrowsEndsOptimizeWithAStatus) {
  surfsup_problem* p = nullptr;
  ASSERT_EQ(surfsup_problem_load_string(text().c_str(), "inline.toml", model_, &p), SURFSUP_OK) << surfsup_last_error();
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / fmt::format("surfsup_capi_throw_{}", ::getpid());
  std::filesystem::remove_all(out);
  const surfsup_progress_fn throwing = [](int evaluation, double, const double*, int, void*) -> int {
    if (evaluation >= 1) throw std::runtime_error("the host's callback failed");
    return 0;
  };
  EXPECT_EQ(surfsup_problem_optimize(p, out.c_str(), throwing, nullptr, nullptr, nullptr), SURFSUP_EVALUATION_FAILED);
  EXPECT_NE(std::string(surfsup_last_error()).find("exception in a callback: the host's callback failed"), std::string::npos)
      << surfsup_last_error();
  EXPECT_EQ(read_history(out / "history.h5").records.size(), 2u);
  EXPECT_EQ(surfsup_problem_dim(p), 2);  // the handle is still usable
  double theta[2], J = 0;
  ASSERT_EQ(surfsup_problem_current_design(p, theta), SURFSUP_OK);
  EXPECT_EQ(surfsup_problem_evaluate(p, theta, &J, nullptr), SURFSUP_OK);
  surfsup_problem_free(p);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace surfsup::design
