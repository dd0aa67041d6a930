#pragma once
// Pick up or leave (object-identification paper, seeds/002 section 6): the ten features of an
// object's oriented bounding box, logistic regression trained by batch gradient descent on
// standardised features, and leave-one-out cross-validation. The model is a small plain struct
// (weights, means, scales, version, LOOCV accuracy) with a text form, so the store can keep it.

#include "core/params.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

constexpr int kBoxFeatureCount = 10;
using BoxFeatures = std::array<double, kBoxFeatureCount>;

/// The paper's ten features from the box's three side lengths (any order; sorted a >= b >= c):
/// volume abc; face areas ab, ac, bc; sides a, b, c; ratios a/b, a/c, b/c (a ratio with a zero
/// denominator is 0). Units: [m^3], [m^2], [m], [-].
BoxFeatures box_features(const Eigen::Vector3d& sides);

/// Names of the ten features, in order (for reports and docs).
const std::array<const char*, kBoxFeatureCount>& box_feature_names();

/// A generic logistic regression fit: p(y = 1 | x) = sigmoid(w . (x - mean) / scale + b).
struct LogisticFit {
  Eigen::VectorXd weights;  ///< on standardised features
  double bias = 0.0;
  Eigen::VectorXd means;   ///< feature means of the training set
  Eigen::VectorXd scales;  ///< feature standard deviations (1 where a feature is constant)
  double loss = 0.0;       ///< final mean log-loss + L2 term
  int iterations = 0;      ///< gradient steps taken (stops early at a vanishing gradient)
};

struct LogisticTrainResult {
  bool ok = false;
  std::string failure;  ///< why not ok: too few samples, one class only, non-finite features
  LogisticFit fit;
  double training_accuracy = 0.0;  ///< share of training samples classified right at 0.5 [0,1]
};

/// Batch gradient descent on the mean log-loss plus params.l2/2 |w|^2. `x` is samples x features,
/// `y` holds 0/1. `warm_start` (optional, same feature count) gives the initial weights and bias.
LogisticTrainResult fit_logistic(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                 const PickupParams& params,
                                 const LogisticFit* warm_start = nullptr);

double logistic_probability(const LogisticFit& fit, const Eigen::VectorXd& x);

struct LoocvResult {
  bool ok = false;
  std::string failure;
  double accuracy = 0.0;                     ///< held-out samples classified right [0,1]
  std::size_t correct = 0;                   ///< [count]
  std::vector<double> held_out_probability;  ///< p(pick up) of each sample, trained without it
};

/// Leave-one-out cross-validation: for each sample, standardise and train on the others (warm
/// started from the fit on all samples, which converges to the same optimum faster), predict it.
/// Needs at least 3 samples with both labels among every n-1 subset.
LoocvResult loocv_logistic(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                           const PickupParams& params);

/// One labelled object: its box features and what a user said (pick up or leave).
struct PickupSample {
  BoxFeatures features{};
  bool pickup = false;
};

/// What the store keeps. `format` is the text layout's version; `version` the model's own
/// number (the caller counts trainings).
struct PickupModel {
  int format = 1;
  std::int64_t version = 0;
  std::array<double, kBoxFeatureCount> weights{};
  double bias = 0.0;
  std::array<double, kBoxFeatureCount> means{};
  std::array<double, kBoxFeatureCount> scales{};
  double loocv_accuracy = -1.0;  ///< -1 when not evaluated [0,1]
  std::size_t samples = 0;       ///< training samples [count]
  std::size_t positives = 0;     ///< of those labelled "pick up" [count]
};

struct PickupTrainResult {
  bool ok = false;
  std::string failure;
  PickupModel model;
  double training_accuracy = 0.0;  ///< [0,1]
  LoocvResult loocv;               ///< filled when LOOCV was asked for
};

/// Trains on all samples; with `with_loocv` also runs LOOCV and stores its accuracy in the model.
PickupTrainResult train_pickup(const std::vector<PickupSample>& samples, const PickupParams& params,
                               bool with_loocv, std::int64_t version);

/// p(pick up) for an object's features; 0.5 for a model that was never trained (samples == 0).
double pickup_probability(const PickupModel& model, const BoxFeatures& features);

/// Text form, one "key values..." line each, doubles printed exactly (17 significant digits).
std::string serialize_pickup_model(const PickupModel& model);

struct PickupModelParse {
  bool ok = false;
  std::string failure;  ///< what was wrong (line and key)
  PickupModel model;
};
PickupModelParse parse_pickup_model(const std::string& text);

}  // namespace metaroom
