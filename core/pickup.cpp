#include "core/pickup.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

namespace metaroom {

BoxFeatures box_features(const Eigen::Vector3d& sides) {
  std::array<double, 3> s = {std::abs(sides.x()), std::abs(sides.y()), std::abs(sides.z())};
  std::sort(s.begin(), s.end(), [](double l, double r) { return l > r; });
  const double a = s[0], b = s[1], c = s[2];
  auto ratio = [](double num, double den) { return den > 0.0 ? num / den : 0.0; };
  return {a * b * c, a * b, a * c, b * c, a, b, c, ratio(a, b), ratio(a, c), ratio(b, c)};
}

const std::array<const char*, kBoxFeatureCount>& box_feature_names() {
  static const std::array<const char*, kBoxFeatureCount> names = {
      "volume", "area_ab", "area_ac",  "area_bc",  "side_a",
      "side_b", "side_c",  "ratio_ab", "ratio_ac", "ratio_bc"};
  return names;
}

namespace {

double sigmoid(double z) {
  // Split by sign so that exp never overflows.
  if (z >= 0.0) return 1.0 / (1.0 + std::exp(-z));
  const double e = std::exp(z);
  return e / (1.0 + e);
}

// log(1 + exp(z)) without overflow.
double softplus(double z) {
  return z > 0.0 ? z + std::log1p(std::exp(-z)) : std::log1p(std::exp(z));
}

std::string check_data(const Eigen::MatrixXd& x, const Eigen::VectorXd& y) {
  if (x.rows() != y.size()) return "feature rows and labels differ in count";
  if (x.rows() < 2) return "at least 2 samples are needed, got " + std::to_string(x.rows());
  if (x.cols() < 1) return "no features";
  if (!x.allFinite()) return "a feature is not finite";
  bool has0 = false, has1 = false;
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    if (y[i] == 0.0) {
      has0 = true;
    } else if (y[i] == 1.0) {
      has1 = true;
    } else {
      return "label " + std::to_string(i) + " is not 0 or 1";
    }
  }
  if (!has0 || !has1) return "labels of both kinds (pick up and leave) are needed";
  return {};
}

}  // namespace

LogisticTrainResult fit_logistic(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                 const PickupParams& params, const LogisticFit* warm_start) {
  LogisticTrainResult result;
  result.failure = check_data(x, y);
  if (!result.failure.empty()) return result;
  if (!(params.learning_rate > 0.0) || params.iterations < 1 || params.l2 < 0.0) {
    result.failure = "learning_rate and iterations must be positive, l2 not negative";
    return result;
  }
  const Eigen::Index n = x.rows();
  const Eigen::Index d = x.cols();
  LogisticFit& fit = result.fit;
  // Standardisation: the paper's features span m^3 to ratios; gradient descent needs a common
  // scale to converge with one step size.
  fit.means = x.colwise().mean().transpose();
  fit.scales.resize(d);
  for (Eigen::Index j = 0; j < d; ++j) {
    const double var = (x.col(j).array() - fit.means[j]).square().mean();
    fit.scales[j] = var > 1e-24 ? std::sqrt(var) : 1.0;
  }
  Eigen::MatrixXd z(n, d);
  for (Eigen::Index j = 0; j < d; ++j) z.col(j) = (x.col(j).array() - fit.means[j]) / fit.scales[j];

  fit.weights = Eigen::VectorXd::Zero(d);
  fit.bias = 0.0;
  if (warm_start && warm_start->weights.size() == d) {
    fit.weights = warm_start->weights;
    fit.bias = warm_start->bias;
  }
  const double nd = static_cast<double>(n);
  Eigen::VectorXd p(n);
  int it = 0;
  for (; it < params.iterations; ++it) {
    const Eigen::VectorXd s = (z * fit.weights).array() + fit.bias;
    for (Eigen::Index i = 0; i < n; ++i) p[i] = sigmoid(s[i]);
    const Eigen::VectorXd r = p - y;
    const Eigen::VectorXd gw = z.transpose() * r / nd + params.l2 * fit.weights;
    const double gb = r.sum() / nd;
    if (gw.squaredNorm() + gb * gb < 1e-20) break;  // converged: the step would change nothing
    fit.weights -= params.learning_rate * gw;
    fit.bias -= params.learning_rate * gb;
  }
  fit.iterations = it;
  const Eigen::VectorXd s = (z * fit.weights).array() + fit.bias;
  double loss = 0.0;
  std::size_t right = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    // -log p = softplus(-s) for y = 1, -log(1 - p) = softplus(s) for y = 0.
    loss += y[i] == 1.0 ? softplus(-s[i]) : softplus(s[i]);
    if ((s[i] >= 0.0) == (y[i] == 1.0)) ++right;
  }
  fit.loss = loss / nd + 0.5 * params.l2 * fit.weights.squaredNorm();
  result.training_accuracy = static_cast<double>(right) / nd;
  result.ok = true;
  return result;
}

double logistic_probability(const LogisticFit& fit, const Eigen::VectorXd& x) {
  if (x.size() != fit.weights.size()) return 0.5;
  const Eigen::VectorXd z = (x - fit.means).cwiseQuotient(fit.scales);
  return sigmoid(fit.weights.dot(z) + fit.bias);
}

LoocvResult loocv_logistic(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                           const PickupParams& params) {
  LoocvResult result;
  result.failure = check_data(x, y);
  if (!result.failure.empty()) return result;
  const Eigen::Index n = x.rows();
  if (n < 3) {
    result.failure = "leave-one-out needs at least 3 samples";
    return result;
  }
  const LogisticTrainResult all = fit_logistic(x, y, params);
  if (!all.ok) {
    result.failure = all.failure;
    return result;
  }
  result.held_out_probability.resize(static_cast<std::size_t>(n));
  Eigen::MatrixXd xs(n - 1, x.cols());
  Eigen::VectorXd ys(n - 1);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index i = 0, r = 0; i < n; ++i) {
      if (i == k) continue;
      xs.row(r) = x.row(i);
      ys[r] = y[i];
      ++r;
    }
    const LogisticTrainResult fold = fit_logistic(xs, ys, params, &all.fit);
    if (!fold.ok) {
      result.failure = "fold without sample " + std::to_string(k) + ": " + fold.failure;
      return result;
    }
    const double prob = logistic_probability(fold.fit, x.row(k).transpose());
    result.held_out_probability[static_cast<std::size_t>(k)] = prob;
    if ((prob >= 0.5) == (y[k] == 1.0)) ++result.correct;
  }
  result.accuracy = static_cast<double>(result.correct) / static_cast<double>(n);
  result.ok = true;
  return result;
}

namespace {

void to_matrix(const std::vector<PickupSample>& samples, Eigen::MatrixXd& x, Eigen::VectorXd& y) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  x.resize(n, kBoxFeatureCount);
  y.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& s = samples[static_cast<std::size_t>(i)];
    for (int j = 0; j < kBoxFeatureCount; ++j) x(i, j) = s.features[static_cast<std::size_t>(j)];
    y[i] = s.pickup ? 1.0 : 0.0;
  }
}

}  // namespace

PickupTrainResult train_pickup(const std::vector<PickupSample>& samples, const PickupParams& params,
                               bool with_loocv, std::int64_t version) {
  PickupTrainResult result;
  Eigen::MatrixXd x;
  Eigen::VectorXd y;
  to_matrix(samples, x, y);
  const LogisticTrainResult fit = fit_logistic(x, y, params);
  if (!fit.ok) {
    result.failure = fit.failure;
    return result;
  }
  PickupModel& m = result.model;
  m.version = version;
  m.bias = fit.fit.bias;
  for (int j = 0; j < kBoxFeatureCount; ++j) {
    const auto u = static_cast<std::size_t>(j);
    m.weights[u] = fit.fit.weights[j];
    m.means[u] = fit.fit.means[j];
    m.scales[u] = fit.fit.scales[j];
  }
  m.samples = samples.size();
  m.positives = static_cast<std::size_t>(y.sum());
  result.training_accuracy = fit.training_accuracy;
  if (with_loocv) {
    result.loocv = loocv_logistic(x, y, params);
    if (!result.loocv.ok) {
      result.failure = "leave-one-out: " + result.loocv.failure;
      return result;
    }
    m.loocv_accuracy = result.loocv.accuracy;
  }
  result.ok = true;
  return result;
}

double pickup_probability(const PickupModel& model, const BoxFeatures& features) {
  if (model.samples == 0) return 0.5;
  double s = model.bias;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kBoxFeatureCount); ++j) {
    const double scale = model.scales[j] != 0.0 ? model.scales[j] : 1.0;
    s += model.weights[j] * (features[j] - model.means[j]) / scale;
  }
  return sigmoid(s);
}

namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string serialize_pickup_model(const PickupModel& model) {
  std::ostringstream os;
  os << "metaroom-pickup-model " << model.format << "\n";
  os << "version " << model.version << "\n";
  os << "samples " << model.samples << "\n";
  os << "positives " << model.positives << "\n";
  os << "loocv_accuracy " << exact(model.loocv_accuracy) << "\n";
  os << "bias " << exact(model.bias) << "\n";
  auto row = [&os](const char* key, const std::array<double, kBoxFeatureCount>& v) {
    os << key;
    for (double e : v) os << ' ' << exact(e);
    os << "\n";
  };
  row("weights", model.weights);
  row("means", model.means);
  row("scales", model.scales);
  return os.str();
}

PickupModelParse parse_pickup_model(const std::string& text) {
  PickupModelParse result;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::map<std::string, int> seen;
  auto fail = [&result, &line_no](const std::string& what) {
    result.failure = "line " + std::to_string(line_no) + ": " + what;
    return result;
  };
  PickupModel& m = result.model;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (seen[key]++) return fail("duplicate key " + key);
    auto read_array = [&ls](std::array<double, kBoxFeatureCount>& v) {
      for (double& e : v) {
        if (!(ls >> e) || !std::isfinite(e)) return false;
      }
      return true;
    };
    bool good = true;
    if (line_no == 1) {
      if (key != "metaroom-pickup-model") return fail("not a pick-up model (header missing)");
      good = static_cast<bool>(ls >> m.format);
      if (good && m.format != 1) return fail("unknown format " + std::to_string(m.format));
    } else if (key == "version") {
      good = static_cast<bool>(ls >> m.version);
    } else if (key == "samples") {
      good = static_cast<bool>(ls >> m.samples);
    } else if (key == "positives") {
      good = static_cast<bool>(ls >> m.positives);
    } else if (key == "loocv_accuracy") {
      good = static_cast<bool>(ls >> m.loocv_accuracy) && std::isfinite(m.loocv_accuracy) &&
             m.loocv_accuracy >= -1.0 && m.loocv_accuracy <= 1.0;
    } else if (key == "bias") {
      good = static_cast<bool>(ls >> m.bias) && std::isfinite(m.bias);
    } else if (key == "weights") {
      good = read_array(m.weights);
    } else if (key == "means") {
      good = read_array(m.means);
    } else if (key == "scales") {
      good = read_array(m.scales);
      for (double s : m.scales) good = good && s > 0.0;
    } else {
      return fail("unknown key " + key);
    }
    std::string extra;
    if (!good) return fail("bad value for " + key);
    if (ls >> extra) return fail("trailing text after " + key);
  }
  for (const char* key : {"metaroom-pickup-model", "version", "samples", "positives",
                          "loocv_accuracy", "bias", "weights", "means", "scales"}) {
    if (!seen.count(key)) {
      result.failure = "missing key " + std::string(key);
      return result;
    }
  }
  if (m.positives > m.samples) {
    result.failure = "positives exceed samples";
    return result;
  }
  result.ok = true;
  return result;
}

}  // namespace metaroom
