#include "daemon/pickup_store.hpp"

#include <map>

namespace metaroom::daemon {

storage::ModelRecord to_model_record(const PickupModel& m) {
  storage::ModelRecord r;
  r.name = kPickupModelName;
  r.parameters.assign(m.weights.begin(), m.weights.end());
  r.parameters.push_back(m.bias);
  r.parameters.insert(r.parameters.end(), m.means.begin(), m.means.end());
  r.parameters.insert(r.parameters.end(), m.scales.begin(), m.scales.end());
  r.loocv_accuracy = m.loocv_accuracy;
  r.sample_count = static_cast<int>(m.samples);
  return r;
}

std::optional<PickupModel> from_model_record(const storage::ModelRecord& r) {
  constexpr std::size_t n = kBoxFeatureCount;
  if (r.parameters.size() != 3 * n + 1 || r.sample_count < 0) return std::nullopt;
  PickupModel m;
  m.version = r.version;
  for (std::size_t i = 0; i < n; ++i) {
    m.weights[i] = r.parameters[i];
    m.means[i] = r.parameters[n + 1 + i];
    m.scales[i] = r.parameters[2 * n + 1 + i];
  }
  m.bias = r.parameters[n];
  m.loocv_accuracy = r.loocv_accuracy;
  m.samples = static_cast<std::size_t>(r.sample_count);
  return m;
}

PickupModelState current_pickup_model(storage::Store& store, const CoreParams& params,
                                      std::int64_t now_ns) {
  PickupModelState out;
  if (auto rec = store.latest_model(kPickupModelName))
    if (auto m = from_model_record(*rec)) out.model = *m;

  // The latest answer per object (a user may change their mind).
  std::map<storage::Id, bool> answers;
  for (const storage::LabelRecord& l : store.labels(0)) {
    if (l.label == "pickup") answers[l.object_id] = true;
    if (l.label == "leave") answers[l.object_id] = false;
  }
  if (answers.size() == out.model.samples) return out;

  std::vector<PickupSample> samples;
  for (const auto& [object_id, pickup] : answers) {
    const auto obj = store.object(object_id, false);
    if (!obj) continue;
    PickupSample s;
    s.pickup = pickup;
    if (obj->features.size() >= static_cast<std::size_t>(kBoxFeatureCount)) {
      for (int i = 0; i < kBoxFeatureCount; ++i) s.features[i] = obj->features[i];
    } else {
      s.features = box_features(obj->box.extents);
    }
    samples.push_back(s);
  }
  const PickupTrainResult trained =
      train_pickup(samples, params.pickup, /*with_loocv=*/true, out.model.version + 1);
  if (!trained.ok) {
    out.note = trained.failure;
    return out;
  }
  storage::ModelRecord rec = to_model_record(trained.model);
  rec.created_ns = now_ns;
  store.store_model(rec);
  if (auto latest = store.latest_model(kPickupModelName))
    if (auto m = from_model_record(*latest)) out.model = *m;
  out.trained = true;
  return out;
}

}  // namespace metaroom::daemon
