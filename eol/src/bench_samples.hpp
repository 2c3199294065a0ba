#pragma once
// What calibrate and report keep of a bench log: per sample (time order) the channels and the
// reference angle (NaN when unpaired) as calib::EolSample, the temperature and the stepping
// position: 32 bytes per sample kept. Samples at the ADC rails (and, on a stepping bench, every
// sample of a position that had one) are not kept but counted.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "anglegw/calib/eol.hpp"
#include "anglegw/eol/pairing.hpp"

namespace anglegw::eol::detail {

struct BenchSamples {
  std::vector<calib::EolSample> samples;
  std::vector<float> temperature_c;
  std::vector<std::int32_t> position;  // stepping run, −1 for none
  void reserve(std::size_t n) {
    samples.reserve(n);
    temperature_c.reserve(n);
    position.reserve(n);
  }
  void push_back(const calib::EolSample& s, float t, std::int32_t p) {
    samples.push_back(s);
    temperature_c.push_back(t);
    position.push_back(p);
  }
  [[nodiscard]] std::size_t size() const { return samples.size(); }
  // Keeps the samples for which keep(i) is true, in order.
  template <typename Keep>
  void keep_if(Keep&& keep) {
    std::size_t out = 0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (!keep(i)) continue;
      samples[out] = samples[i];
      temperature_c[out] = temperature_c[i];
      position[out] = position[i];
      ++out;
    }
    samples.resize(out);
    temperature_c.resize(out);
    position.resize(out);
    samples.shrink_to_fit();
    temperature_c.shrink_to_fit();
    position.shrink_to_fit();
  }
};

// The log's samples in time order (a copy only when the log is not in order).
class TimeOrdered {
 public:
  explicit TimeOrdered(const EolLog& log);
  [[nodiscard]] std::span<const RawSample> samples() const { return view_; }

 private:
  std::vector<RawSample> sorted_;
  std::span<const RawSample> view_;
};

struct Pairing {
  PairingSummary summary;
  std::vector<double> reference_deg;   // per sample in time order, NaN: unpaired
  std::vector<std::int32_t> position;  // per sample, −1
  std::vector<bool> saturated_position;  // per stepping run: a sample of it was at a rail
};

// Pairs the time-ordered samples with the log's references (nothing when it has none).
[[nodiscard]] Pairing pair(std::span<const RawSample> samples, const EolLog& log, const PairingOptions& options);

}  // namespace anglegw::eol::detail
