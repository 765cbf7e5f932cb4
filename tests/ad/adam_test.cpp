// Adam (ad/adam.h): the first step's size, the learning-rate schedule, clipping, validation.
#include <gtest/gtest.h>

#include "ad/adam.h"
#include "core/error.h"

namespace surfsup::ad {
namespace {

TEST(Adam, FirstStepMovesEachParameterByTheLearningRate) {
  // With bias correction, step 1 gives m_hat = g and v_hat = g^2: x moves by lr * sign(g).
  AdamSettings s;
  s.lr_initial = 0.01;
  s.lr_final = 0.0;
  Adam adam(s, 3);
  Eigen::VectorXf x = Eigen::VectorXf::Zero(3), g(3);
  g << 2.0f, -0.5f, 1e-3f;
  adam.step(x, g);
  EXPECT_NEAR(x[0], -0.01f, 1e-6f);
  EXPECT_NEAR(x[1], 0.01f, 1e-6f);
  EXPECT_NEAR(x[2], -0.01f * 1e-3f / (1e-3f + 1e-8f), 1e-6f);
}

TEST(Adam, LearningRateScheduleAndClipping) {
  AdamSettings s;
  s.lr_initial = 1e-4;
  s.lr_final = 1e-6;
  s.decay = 0.1;
  s.decay_steps = 100;
  EXPECT_DOUBLE_EQ(s.learning_rate(0), 1e-4);
  EXPECT_NEAR(s.learning_rate(100), (1e-4 - 1e-6) * 0.1 + 1e-6, 1e-18);
  s.clip_norm = 1.0;
  Adam adam(s, 2);
  Eigen::VectorXf x = Eigen::VectorXf::Zero(2), g(2);
  g << 3.0f, 4.0f;
  EXPECT_DOUBLE_EQ(adam.step(x, g), 5.0);  // the norm before clipping
  AdamSettings bad = s;
  bad.lr_final = 1.0;
  EXPECT_THROW(bad.validate(), Error);
}

}  // namespace
}  // namespace surfsup::ad
