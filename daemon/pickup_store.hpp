#pragma once
// The pick-up classifier (core/pickup.hpp) as the store keeps it: a ModelRecord named "pickup"
// whose parameters are weights[10], bias, means[10], scales[10]; trained again from the users'
// labels (`metaroomctl label OBJECT pickup|leave`) whenever their count differs from the latest
// model's sample count.
//
// Threading: free functions on the caller's Store.

#include "core/params.hpp"
#include "core/pickup.hpp"
#include "storage/store.hpp"

#include <optional>
#include <string>

namespace metaroom::daemon {

inline constexpr const char* kPickupModelName = "pickup";

storage::ModelRecord to_model_record(const PickupModel& model);
/// nullopt when the record does not have the layout above.
std::optional<PickupModel> from_model_record(const storage::ModelRecord& record);

struct PickupModelState {
  PickupModel model;     ///< samples == 0: never trained (probabilities are then 0.5)
  bool trained = false;  ///< this call trained and stored a new version
  std::string note;      ///< why no model could be trained, when it could not
};

/// The latest model, trained again first when the labels changed (needs at least three labelled
/// objects and both answers among them).
PickupModelState current_pickup_model(storage::Store& store, const CoreParams& params,
                                      std::int64_t now_ns);

}  // namespace metaroom::daemon
