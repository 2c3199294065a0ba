#pragma once
// One temperature set of `anglegw calibrate`: the method's fit, radius rejection, the noise and
// bound from what the model cannot explain, residuals, and the pairing check.
#include <string>
#include <vector>

#include "anglegw/eol/calibrate.hpp"
#include "bench_samples.hpp"

namespace anglegw::eol::detail {

struct SetContext {
  bool stepping = false;                    // the samples carry stepping positions
  std::size_t saturated = 0;                // samples of the log at the ADC rails (left out)
  std::vector<double> saturated_positions;  // stepping positions left out for that (reference angles)
};

[[nodiscard]] Result<CalibrationSetResult, std::string> fit_set(BenchSamples&& bench, const CalibrateOptions& options,
                                                                const SetContext& context);

}  // namespace anglegw::eol::detail
