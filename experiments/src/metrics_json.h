#pragma once
// Private to proprio_experiments: the JSON form of the metrics (nlohmann stays out of the public
// headers).

#include <nlohmann/json.hpp>

#include "proprio/experiments/metrics.h"

namespace proprio {

/// A number, or null when it is not finite.
nlohmann::json jsonNumber(double v);
nlohmann::json toJson(const Stat& stat);
nlohmann::json toJson(const Metrics& metrics);
nlohmann::json toJson(const MultiMetrics& metrics);

}  // namespace proprio
