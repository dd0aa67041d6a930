// Pick up or leave (seeds/002 section 6): box features, logistic regression by batch gradient
// descent checked against a closed form and a separable case, LOOCV against a brute-force loop,
// and the model's text form.

#include "core/pickup.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace metaroom;

TEST(Pickup, TenBoxFeaturesFollowThePaperFromSortedSides) {
  const BoxFeatures f = box_features(Eigen::Vector3d(0.2, 0.5, 0.1));  // a=0.5 b=0.2 c=0.1
  const double expect[kBoxFeatureCount] = {
      0.5 * 0.2 * 0.1, 0.5 * 0.2, 0.5 * 0.1, 0.2 * 0.1, 0.5, 0.2, 0.1,
      0.5 / 0.2,       0.5 / 0.1, 0.2 / 0.1};
  for (int i = 0; i < kBoxFeatureCount; ++i)
    EXPECT_NEAR(f[static_cast<std::size_t>(i)], expect[i], 1e-12) << box_feature_names()[i];
  const BoxFeatures flat = box_features(Eigen::Vector3d(0.3, 0.0, 0.2));
  EXPECT_EQ(flat[8], 0.0);  // a/c with c = 0 is reported as 0, not infinity
}

TEST(Pickup, GradientDescentReachesTheClosedFormOnABinaryFeature) {
  // One binary feature: the maximum-likelihood model predicts each group's label frequency,
  // p(y|x=0) = 3/10 and p(y|x=1) = 8/10, whatever the standardisation.
  Eigen::MatrixXd x(20, 1);
  Eigen::VectorXd y(20);
  for (int i = 0; i < 20; ++i) {
    x(i, 0) = i < 10 ? 0.0 : 1.0;
    y[i] = (i < 10) ? (i < 3 ? 1.0 : 0.0) : (i < 18 ? 1.0 : 0.0);
  }
  PickupParams p;
  p.l2 = 0.0;
  p.iterations = 200000;
  const auto r = fit_logistic(x, y, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_LT(r.fit.iterations, p.iterations) << "did not converge";
  EXPECT_NEAR(logistic_probability(r.fit, Eigen::VectorXd::Constant(1, 0.0)), 0.3, 1e-6);
  EXPECT_NEAR(logistic_probability(r.fit, Eigen::VectorXd::Constant(1, 1.0)), 0.8, 1e-6);
  // Loss at the optimum: -(3 ln .3 + 7 ln .7 + 8 ln .8 + 2 ln .2) / 20.
  const double loss =
      -(3 * std::log(0.3) + 7 * std::log(0.7) + 8 * std::log(0.8) + 2 * std::log(0.2)) / 20.0;
  EXPECT_NEAR(r.fit.loss, loss, 1e-9);
}

// Small boxes (cups, cartons) are picked up, large ones (chairs, boxes of furniture size) left.
std::vector<PickupSample> separable_boxes(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> small(0.04, 0.25), large(0.45, 1.2);
  std::vector<PickupSample> out;
  for (int i = 0; i < n; ++i) {
    const bool pick = i % 2 == 0;
    auto& d = pick ? small : large;
    out.push_back({box_features(Eigen::Vector3d(d(rng), d(rng), d(rng))), pick});
  }
  return out;
}

TEST(Pickup, ASeparableSetIsLearnedWithoutTrainingErrors) {
  const auto samples = separable_boxes(11, 40);
  const auto r = train_pickup(samples, PickupParams{}, false, 1);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.training_accuracy, 1.0);
  for (const auto& s : samples) EXPECT_EQ(pickup_probability(r.model, s.features) >= 0.5, s.pickup);
  EXPECT_GT(pickup_probability(r.model, box_features(Eigen::Vector3d(0.08, 0.06, 0.12))), 0.9);
  EXPECT_LT(pickup_probability(r.model, box_features(Eigen::Vector3d(0.6, 0.6, 0.9))), 0.1);
  EXPECT_EQ(r.model.samples, 40u);
  EXPECT_EQ(r.model.positives, 20u);
}

TEST(Pickup, LoocvEqualsABruteForceLoopOfIndependentTrainings) {
  // Overlapping classes, so that some held-out samples are wrong and accuracy is informative.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.12);
  Eigen::MatrixXd x(24, 3);
  Eigen::VectorXd y(24);
  for (int i = 0; i < 24; ++i) {
    y[i] = i % 2;
    for (int j = 0; j < 3; ++j) x(i, j) = (y[i] == 1.0 ? 0.36 : 0.42) + noise(rng) * (j + 1);
  }
  PickupParams p;
  p.l2 = 0.01;
  p.iterations = 100000;
  const auto loocv = loocv_logistic(x, y, p);
  ASSERT_TRUE(loocv.ok) << loocv.failure;
  std::size_t correct = 0;
  for (int k = 0; k < 24; ++k) {
    Eigen::MatrixXd xs(23, 3);
    Eigen::VectorXd ys(23);
    for (int i = 0, r = 0; i < 24; ++i) {
      if (i == k) continue;
      xs.row(r) = x.row(i);
      ys[r++] = y[i];
    }
    const auto fold = fit_logistic(xs, ys, p);  // from zero, its own standardisation
    ASSERT_TRUE(fold.ok);
    const double prob = logistic_probability(fold.fit, x.row(k).transpose());
    EXPECT_NEAR(loocv.held_out_probability[static_cast<std::size_t>(k)], prob, 1e-5) << k;
    correct += (prob >= 0.5) == (y[k] == 1.0);
  }
  EXPECT_EQ(loocv.correct, correct);
  EXPECT_DOUBLE_EQ(loocv.accuracy, static_cast<double>(correct) / 24.0);
  EXPECT_GT(loocv.accuracy, 0.5);
  EXPECT_LT(loocv.accuracy, 1.0);
}

TEST(Pickup, TrainingStoresTheLoocvAccuracyInTheModel) {
  const auto r = train_pickup(separable_boxes(3, 30), PickupParams{}, true, 7);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.model.loocv_accuracy, r.loocv.accuracy);
  EXPECT_GE(r.model.loocv_accuracy, 0.9);
  EXPECT_EQ(r.model.version, 7);
}

TEST(Pickup, BadTrainingDataIsReportedNotThrown) {
  PickupParams p;
  EXPECT_NE(train_pickup({}, p, false, 1).failure.find("at least 2"), std::string::npos);
  std::vector<PickupSample> one_class = separable_boxes(1, 6);
  for (auto& s : one_class) s.pickup = true;
  EXPECT_NE(train_pickup(one_class, p, false, 1).failure.find("both kinds"), std::string::npos);
  std::vector<PickupSample> nan = separable_boxes(1, 6);
  nan[2].features[4] = std::nan("");
  EXPECT_NE(train_pickup(nan, p, false, 1).failure.find("not finite"), std::string::npos);
  // LOOCV with a fold that loses the only sample of a class.
  std::vector<PickupSample> lonely = separable_boxes(1, 6);
  for (auto& s : lonely) s.pickup = false;
  lonely[0].pickup = true;
  const auto r = train_pickup(lonely, p, true, 1);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("leave-one-out"), std::string::npos) << r.failure;
}

TEST(Pickup, TheTextFormRoundTripsExactly) {
  const auto r = train_pickup(separable_boxes(9, 20), PickupParams{}, true, 42);
  ASSERT_TRUE(r.ok);
  const std::string text = serialize_pickup_model(r.model);
  const auto back = parse_pickup_model(text);
  ASSERT_TRUE(back.ok) << back.failure;
  EXPECT_EQ(back.model.version, 42);
  EXPECT_EQ(back.model.weights, r.model.weights);
  EXPECT_EQ(back.model.means, r.model.means);
  EXPECT_EQ(back.model.scales, r.model.scales);
  EXPECT_EQ(back.model.bias, r.model.bias);
  EXPECT_EQ(back.model.loocv_accuracy, r.model.loocv_accuracy);
  EXPECT_EQ(serialize_pickup_model(back.model), text);
}

TEST(Pickup, MalformedModelTextIsAClearError) {
  const auto r = train_pickup(separable_boxes(9, 20), PickupParams{}, false, 1);
  const std::string good = serialize_pickup_model(r.model);
  EXPECT_NE(parse_pickup_model("hello\n").failure.find("not a pick-up model"), std::string::npos);
  EXPECT_NE(parse_pickup_model(good + "colour 3\n").failure.find("unknown key colour"),
            std::string::npos);
  const auto cut = parse_pickup_model(good.substr(0, good.find("scales")));
  EXPECT_NE(cut.failure.find("missing key scales"), std::string::npos) << cut.failure;
  const auto bad = parse_pickup_model(good.substr(0, good.find("bias")) + "bias nan\n" +
                                      good.substr(good.find("weights")));
  EXPECT_NE(bad.failure.find("bad value for bias"), std::string::npos) << bad.failure;
  EXPECT_FALSE(parse_pickup_model("").ok);
}

TEST(Pickup, AnUntrainedModelIsUndecided) {
  EXPECT_EQ(pickup_probability(PickupModel{}, box_features(Eigen::Vector3d(1, 1, 1))), 0.5);
}

}  // namespace
