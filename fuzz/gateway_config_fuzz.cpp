// libFuzzer target: the gateway's and the simulator's TOML configs on arbitrary text (seeded from
// configs/); a gateway config that parses is built into a Gateway (with the embedded DBC and no
// store: the fuzzer reads no file it names) and ticked; for a simulator config that loads, the
// first frames it generates.
// Invariants: no crash, no sanitizer report, no exception out of the parsers; every refusal has a
// message; every value the reader accepts builds a Gateway or is refused with a message (never
// undefined behaviour from an unchecked value: UBSan checks the casts); a loaded simulator config
// either is refused by sim::Simulator::create with a message or yields frames with finite truth
// angles and timestamps that never go backwards.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/sim/simulator.hpp"

namespace {

using namespace anglegw;

const dbc::Database& shipped_dbc() {
  static const dbc::Database db = [] {
    auto loaded = sim::load_simulator_dbc("");
    if (!loaded) std::abort();
    return std::move(loaded.value());
  }();
  return db;
}

// Builds a Gateway from an accepted configuration and runs its schedule once.
void build_gateway(config::GatewayConfig config) {
  config.dbc_path.clear();                                   // the embedded anglegw.dbc
  config.calib_path = "/nonexistent/anglegw-fuzz/calib.json";  // no store: never read or written
  for (const auto& sensor : config.sensors) {
    for (const auto& [key, value] : sensor.roles) {
      if (key.ends_with("_dbc")) return;  // another DBC file to load: the fuzzer reads no named file
    }
  }
  auto gateway = gateway::Gateway::create(config, [](const std::string&, bool) {}, /*persist=*/false);
  if (!gateway) {
    if (gateway.error().message.empty()) std::abort();
    return;
  }
  gateway::OutputBuffer out;
  gateway.value()->tick(1'700'000'000'000'000'000, out);
  const std::int64_t next = gateway.value()->next_deadline_ns();
  if (next <= 1'700'000'000'000'000'000) std::abort();  // a period of 0 ns would spin
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  if (auto config = config::parse_config(text, "fuzz.toml"); !config) {
    if (config.error().message.empty()) std::abort();
  } else {
    build_gateway(std::move(config).value());
  }

  auto sim_config = sim::parse_simulator_config(text, {}, "fuzz.toml");
  if (!sim_config) {
    if (sim_config.error().message.empty()) std::abort();
    return 0;
  }
  auto simulator = sim::Simulator::create(sim_config.value(), shipped_dbc());
  if (!simulator) {
    if (simulator.error().message.empty()) std::abort();
    return 0;
  }
  sim::SimFrame frame;
  std::int64_t last_ns = INT64_MIN;
  for (int i = 0; i < 2000 && simulator->next(frame); ++i) {
    if (frame.kind == sim::SimFrameKind::kSensor && !std::isfinite(frame.angle_deg)) std::abort();
    if (frame.frame.timestamp_ns < last_ns) std::abort();
    last_ns = frame.frame.timestamp_ns;
  }
  return 0;
}
