#include "anglegw/gateway/gateway.hpp"

#include <nlohmann/json.hpp>

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <limits>
#include <optional>

#include "anglegw/gateway/command_key.hpp"
#include "anglegw/gateway/freshness_file.hpp"

namespace anglegw::gateway {

struct Gateway::Build {
  config::GatewayConfig config;
  config::Binding binding;
  std::vector<SensorPipeline> pipelines;
  std::vector<std::filesystem::path> store_paths;
  std::vector<calib::StoreLock> locks;  // the stores not locked before
  std::unique_ptr<protocol::CommandAuthenticator> authenticator;
};

namespace {

// The sensor's store, or nullopt when there is none yet; an unreadable store is an error (a
// gateway that overwrote it would lose the calibration).
Result<std::optional<calib::SensorCalibration>, Error> load_store(const std::filesystem::path& store,
                                                                        const config::SensorConfig& sensor,
                                                                        bool accept_foreign,
                                                                        const Gateway::LogFunction& log) {
  auto loaded = calib::load_calibration(store);
  if (loaded) {
    for (const auto& warning : loaded->warnings) log(warning, true);
    if (loaded->from_backup) log(store.string() + ": using the last good copy " + loaded->source.string(), true);
    auto owned = calib::check_owner(*loaded, {sensor.number, sensor.unit_id, accept_foreign});
    if (!owned) return unexpected(calib::to_error(owned.error()));
    for (const auto& warning : owned.value()) log(warning, true);
    return std::optional<calib::SensorCalibration>(loaded->calibration);
  }
  if (loaded.error().status != calib::CalibStatus::kNotFound) return unexpected(calib::to_error(loaded.error()));
  log(store.string() + ": no calibration store yet; sensor " + std::to_string(sensor.number) +
          " runs uncalibrated (online adaptation " + (sensor.online == config::OnlineMethod::kOff ? "off" : "on") + ")",
      false);
  return std::optional<calib::SensorCalibration>();
}

struct FdOutput {
  int sensor = 0;
  const protocol::BoundMessage* message = nullptr;
};

// The first output message of the binding that is CAN FD, if any.
std::optional<FdOutput> fd_output(const config::Binding& binding) {
  for (const auto& sensor : binding.sensors) {
    for (auto slot : {protocol::MessageSlot::kAngleOut, protocol::MessageSlot::kGwStatus,
                      protocol::MessageSlot::kCalibParams, protocol::MessageSlot::kCalibAck}) {
      const auto* message = sensor.roles->message(slot);
      if (message != nullptr && message->fd) return FdOutput{sensor.number, message};
    }
  }
  return std::nullopt;
}

}  // namespace

Result<Gateway::Build, Error> Gateway::build(const config::GatewayConfig& config, const LogFunction& log,
                                             bool lock_stores, const std::vector<calib::StoreLock>& held) {
  if (auto valid = config::validate(config); !valid) return unexpected(valid.error());
  Build build;
  build.config = config;
  auto binding = config::bind(config);
  if (!binding) return unexpected(binding.error());
  build.binding = std::move(binding.value());
  if (!config.command_key_file.empty()) {
    auto key = load_command_key(config.command_key_file);
    if (!key) return unexpected(key.error());
    auto authenticator = protocol::CommandAuthenticator::create(key.value());
    if (!authenticator) return unexpected(authenticator.error());
    build.authenticator = std::make_unique<protocol::CommandAuthenticator>(std::move(authenticator.value()));
  }
  for (const config::SensorConfig& sensor : config.sensors) {
    if (!sensor.enabled) continue;
    const std::filesystem::path store = calib::store_path_for(config.calib_path, sensor.number);
    const bool already_held = std::any_of(held.begin(), held.end(), [&](const auto& l) { return l.store() == store; });
    if (lock_stores && !already_held) {
      auto lock = calib::StoreLock::acquire(store);
      if (!lock) return unexpected(calib::to_error(lock.error()).with_context("sensor " + std::to_string(sensor.number)));
      build.locks.push_back(std::move(lock.value()));
    }
    auto stored = load_store(store, sensor, config.accept_foreign_store, log);
    if (!stored) return unexpected(stored.error());
    auto pipeline = SensorPipeline::create(sensor, *build.binding.roles(sensor.number), stored.value());
    if (!pipeline) return unexpected(pipeline.error().with_context("sensor " + std::to_string(sensor.number)));
    auto freshness = load_freshness(freshness_path(store));
    if (!freshness) return unexpected(freshness.error());
    pipeline->set_command_freshness(freshness.value());
    pipeline->set_authenticator(build.authenticator.get());
    build.pipelines.push_back(std::move(pipeline.value()));
    build.store_paths.push_back(store);
  }
  if (build.pipelines.empty()) return unexpected(Error::usage("no sensor is enabled in the configuration"));
  // Two sensors must not listen to the same frames.
  const auto& sensors = build.binding.sensors;
  for (std::size_t a = 0; a < sensors.size(); ++a) {
    for (std::size_t b = a + 1; b < sensors.size(); ++b) {
      if (sensors[a].roles->message(protocol::MessageSlot::kSensorRaw)->key() ==
          sensors[b].roles->message(protocol::MessageSlot::kSensorRaw)->key()) {
        return unexpected(Error::bad_data("two sensors read the same input message"));
      }
    }
  }
  for (const auto& warning : build.binding.warnings) log(warning, false);
  return build;
}

Result<std::unique_ptr<Gateway>, Error> Gateway::create(const config::GatewayConfig& config, LogFunction log,
                                                        bool persist) {
  auto built = build(config, log, persist, {});
  if (!built) return unexpected(built.error());
  std::unique_ptr<Gateway> gateway(new Gateway());
  gateway->log_ = std::move(log);
  gateway->persist_ = persist;
  gateway->command_done_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (gateway->command_done_fd_ < 0) return unexpected(Error::io("eventfd: cannot create the command wake-up"));
  gateway->install(std::move(built.value()));
  return gateway;
}

void Gateway::install(Build built) {
  settle_commands_before_install();
  store_writer_.reset();  // joins the old worker (it writes what is pending): nothing in flight
  authenticator_ = std::move(built.authenticator);  // the pipelines point to it
  config_ = std::move(built.config);
  binding_ = std::move(built.binding);
  pipelines_ = std::move(built.pipelines);
  store_paths_ = built.store_paths;
  // The locks of the stores in use now: kept from before, or taken by the build.
  std::vector<calib::StoreLock> locks;
  for (const auto& path : store_paths_) {
    for (auto* pool : {&locks_, &built.locks}) {
      const auto it = std::find_if(pool->begin(), pool->end(), [&](const auto& l) { return l.store() == path; });
      if (it == pool->end()) continue;
      locks.push_back(std::move(*it));
      pool->erase(it);
      break;
    }
  }
  locks_ = std::move(locks);
  posted_generation_.assign(pipelines_.size(), 0);
  last_online_post_ns_.assign(pipelines_.size(), std::numeric_limits<std::int64_t>::min());
  command_budgets_.assign(pipelines_.size(), WriteBudget{});
  freshness_budgets_.assign(pipelines_.size(), WriteBudget{});
  command_tickets_.assign(pipelines_.size(), 0);
  std::vector<calib::SensorCalibration> contents;
  for (auto& pipeline : pipelines_) {
    pipeline.set_command_writer(&Gateway::write_command, this);
    contents.push_back(pipeline.calibration_for_store());
  }
  if (persist_) {
    store_writer_ = std::make_unique<StoreWriter>(std::move(built.store_paths), std::move(contents), command_done_fd_);
  }
}

Gateway::~Gateway() {
  if (unflushed_) flush_stores();
  store_writer_.reset();  // its worker writes to the eventfd until it stops
  if (command_done_fd_ >= 0) ::close(command_done_fd_);
}

SensorPipeline::CommandWrite Gateway::write_command(void* context, const SensorPipeline& pipeline,
                                                   std::uint32_t freshness, bool save) {
  auto* gateway = static_cast<Gateway*>(context);
  for (std::size_t i = 0; i < gateway->pipelines_.size(); ++i) {
    if (&gateway->pipelines_[i] != &pipeline) continue;
    if (!gateway->store_writer_) return SensorPipeline::CommandWrite::kNoStore;
    const std::int64_t now = gateway->now_ns_;
    // Accepted commands within the budget (≤ 1/s, ≤ 30/h); SAVE also writes the store now.
    if (!gateway->freshness_budgets_[i].allows(now) || (save && !gateway->command_budgets_[i].allows(now))) {
      return SensorPipeline::CommandWrite::kBusy;
    }
    gateway->freshness_budgets_[i].take(now);
    const PersistState* state = nullptr;
    if (save) {
      gateway->command_budgets_[i].take(now);
      state = &pipeline.persist_state();
      gateway->posted_generation_[i] = state->generation;
    }
    gateway->command_tickets_[i] = gateway->store_writer_->post_command(i, freshness, state);
    return SensorPipeline::CommandWrite::kPosted;
  }
  return SensorPipeline::CommandWrite::kBusy;
}

void Gateway::answer_commands(std::int64_t now_ns, OutputBuffer& out) noexcept {
  if (!carried_outcomes_.empty()) [[unlikely]] {
    for (const auto& [sensor, durable] : carried_outcomes_) {
      for (auto& pipeline : pipelines_) {
        if (pipeline.sensor_number() == sensor) pipeline.complete_command(durable, now_ns, out);
      }
    }
    carried_outcomes_.clear();
  }
  if (!store_writer_) return;
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    if (command_tickets_[i] == 0 || store_writer_->command_done(i) < command_tickets_[i]) continue;
    command_tickets_[i] = 0;
    pipelines_[i].complete_command(store_writer_->command_ok(i), now_ns, out);
  }
}

bool Gateway::commands_in_flight() const noexcept {
  return !carried_outcomes_.empty() ||
         std::any_of(command_tickets_.begin(), command_tickets_.end(), [](std::uint64_t t) { return t != 0; });
}

void Gateway::wait_for_commands() {
  if (!store_writer_) return;
  for (std::size_t i = 0; i < command_tickets_.size(); ++i) {
    if (command_tickets_[i] != 0) store_writer_->wait_for_command(i);
  }
}

void Gateway::settle_commands_before_install() {
  if (!store_writer_) return;
  wait_for_commands();
  for (std::size_t i = 0; i < command_tickets_.size(); ++i) {
    if (command_tickets_[i] == 0) continue;
    carried_outcomes_.emplace_back(pipelines_[i].sensor_number(), store_writer_->command_ok(i));
    command_tickets_[i] = 0;
  }
}

void Gateway::drain_store_messages() noexcept {
  if (!store_writer_ || !store_writer_->has_messages()) return;
  try {
    for (const auto& message : store_writer_->take_messages()) log_(message.text, message.error);
  } catch (...) {
    // A log sink that throws loses its lines, never the gateway.
  }
}

void Gateway::start() noexcept {
  if (started_) return;
  started_ = true;
  try {
    write_start_records();
  } catch (...) {
    // Only the log sink can throw here; the records are written or distrusted all the same.
  }
}

void Gateway::process(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept {
  if (!started_) [[unlikely]] start();
  unflushed_ = true;
  now_ns_ = now_ns;
  for (auto& pipeline : pipelines_) {
    if (pipeline.accepts(frame)) {
      pipeline.on_frame(frame, now_ns, out);
      return;
    }
  }
}

void Gateway::tick(std::int64_t now_ns, OutputBuffer& out) noexcept {
  if (!started_) [[unlikely]] start();
  unflushed_ = true;
  for (auto& pipeline : pipelines_) {
    if (pipeline.next_deadline_ns() <= now_ns || pipeline.next_deadline_ns() == std::numeric_limits<std::int64_t>::max()) {
      pipeline.on_tick(now_ns, out);
    }
  }
}

std::int64_t Gateway::next_deadline_ns() const noexcept {
  std::int64_t next = std::numeric_limits<std::int64_t>::max();
  for (const auto& pipeline : pipelines_) next = std::min(next, pipeline.next_deadline_ns());
  return next;
}

void Gateway::persist(std::int64_t now_ns) noexcept {
  if (!store_writer_) return;
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    pipelines_[i].set_store_counts(store_writer_->writes(i), store_writer_->failures(i));
    // The start record was just written: the first periodic write is one interval later.
    if (last_online_post_ns_[i] == std::numeric_limits<std::int64_t>::min()) last_online_post_ns_[i] = now_ns;
    const PersistState& state = pipelines_[i].persist_state();
    if (state.generation == posted_generation_[i]) continue;
    const auto interval_ns = static_cast<std::int64_t>(pipelines_[i].config().online_persist_interval_s * 1e9);
    // A command's change goes at once while the budget allows, else with the next periodic write.
    const bool urgent = state.urgent_generation > posted_generation_[i] && command_budgets_[i].take(now_ns);
    if (!urgent && now_ns - last_online_post_ns_[i] < interval_ns) continue;
    last_online_post_ns_[i] = now_ns;
    store_writer_->post(i, state);
    ++store_posts_;
    posted_generation_[i] = state.generation;
  }
  drain_store_messages();
}

void Gateway::write_start_records() {
  if (!store_writer_) return;
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    const bool saved = store_writer_->save_now(i, pipelines_[i].calibration_for_store());
    drain_store_messages();
    if (saved) continue;
    log_(store_paths_[i].string() + ": cannot record that a gateway holds the store; sensor " +
             std::to_string(pipelines_[i].sensor_number()) + " does not trust a stored turn",
         true);
    pipelines_[i].distrust_turn();
  }
  unflushed_ = true;  // a stop before any frame still writes the clean-stop record
}

void Gateway::flush_stores() {
  if (unflushed_) write_stores(true);
}

void Gateway::write_stores(bool clean_stop) {
  unflushed_ = false;
  if (!store_writer_) return;
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    // The current state, not the last posted snapshot (which lags the angle).
    store_writer_->replace(i, pipelines_[i].calibration_for_store(clean_stop));
    posted_generation_[i] = pipelines_[i].persist_state().generation;
  }
  store_writer_->flush();
  drain_store_messages();
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    pipelines_[i].set_store_counts(store_writer_->writes(i), store_writer_->failures(i));
  }
}

Result<void, Error> Gateway::reload(const config::GatewayConfig& config, bool output_can_fd) {
  // The sockets are opened once: an interface change needs a restart.
  if (config.iface_in != config_.iface_in) {
    return unexpected(Error::usage("[gateway] iface_in: " + config_.iface_in + " -> " + config.iface_in +
                                   " needs a restart (the input socket is open on " + config_.iface_in + ")"));
  }
  if (config.iface_out != config_.iface_out) {
    return unexpected(Error::usage("[gateway] iface_out: " + config_.iface_out + " -> " + config.iface_out +
                                   " needs a restart (the output socket is open on " + config_.iface_out + ")"));
  }
  // The stores as they are on disk now (a calibration written since start applies); the runtime
  // state comes from the running pipelines, which are newer than any store.
  auto built = build(config, log_, persist_, locks_);
  if (!built) return unexpected(built.error());
  if (!output_can_fd) {
    if (const auto fd = fd_output(built->binding)) {
      return unexpected(Error::usage("sensor " + std::to_string(fd->sensor) + ": roles." +
                                     std::string(protocol::to_string(fd->message->slot)) + "_message: " +
                                     fd->message->message->name + " is CAN FD but " + config_.iface_out +
                                     " is classic CAN: needs another interface and a restart"));
    }
  }
  for (auto& pipeline : built->pipelines) {
    for (const auto& previous : pipelines_) {
      if (previous.sensor_number() == pipeline.sensor_number()) pipeline.adopt(previous);
    }
  }
  install(std::move(built.value()));
  write_stores(false);  // the state under the new configuration (and store paths), at once
  return {};
}

void Gateway::set_bus_state(BusStateValue state) noexcept {
  for (auto& pipeline : pipelines_) pipeline.set_bus_state(state);
}

void Gateway::add_dropped(std::size_t sensor_index, std::uint64_t frames) noexcept {
  if (sensor_index < pipelines_.size()) pipelines_[sensor_index].add_dropped(frames);
}

std::vector<protocol::FrameKey> Gateway::input_keys() const {
  std::vector<protocol::FrameKey> keys;
  for (const auto& sensor : binding_.sensors) {
    for (auto slot : {protocol::MessageSlot::kSensorRaw, protocol::MessageSlot::kCalibCmd}) {
      if (const auto* message = sensor.roles->message(slot)) keys.push_back(message->key());
    }
  }
  return keys;
}

int Gateway::sensor_index_of_output(const protocol::Frame& frame) const noexcept {
  for (std::size_t i = 0; i < binding_.sensors.size(); ++i) {
    for (auto slot : {protocol::MessageSlot::kAngleOut, protocol::MessageSlot::kGwStatus,
                      protocol::MessageSlot::kCalibParams, protocol::MessageSlot::kCalibAck}) {
      const auto* message = binding_.sensors[i].roles->message(slot);
      if (message && message->id == frame.id && message->extended == frame.extended) return static_cast<int>(i);
    }
  }
  return -1;
}

bool Gateway::any_fd_output() const noexcept { return fd_output(binding_).has_value(); }

std::string Gateway::stats_json(std::int64_t wall_clock_ns, const LinkStats* link) const {
  nlohmann::json sensors = nlohmann::json::array();
  for (const auto& pipeline : pipelines_) {
    const PipelineCounters& c = pipeline.counters();
    sensors.push_back({{"sensor", pipeline.sensor_number()},
                       {"received", c.received},
                       {"used", c.used},
                       {"sent", c.sent},
                       {"dropped", c.dropped},
                       {"rejected_crc", c.e2e.crc_error},
                       {"rejected_length", c.e2e.length_error},
                       {"rejected_repeated", c.e2e.repeated},
                       {"lost", c.e2e.lost_frames},
                       {"resync", c.e2e.resync},
                       {"signal_faults", c.signal_faults},
                       {"radius_faults", c.radius_faults},
                       {"step_faults", c.step_faults},
                       {"status_faults", c.status_faults},
                       {"stuck_faults", c.stuck_faults},
                       {"input_saturated", c.input_saturated},
                       {"input_timeouts", c.input_timeouts},
                       {"saturated", c.saturated},
                       {"withheld", c.withheld},
                       {"commands", c.commands},
                       {"commands_refused", c.commands_refused},
                       {"commands_refused_auth", c.commands_refused_auth},
                       {"acks_suppressed", c.acks_suppressed},
                       {"online_updates", c.online_updates},
                       {"store_writes", c.store_writes},
                       {"store_failures", c.store_failures},
                       {"calibrated", pipeline.calibrated()},
                       {"turn_unknown", pipeline.turn_unknown()},
                       {"angle_deg", pipeline.last_angle_deg()},
                       {"rate_deg_s", pipeline.last_rate_deg_s()},
                       {"temperature_c", pipeline.temperature_c()},
                       {"input_period_ms", pipeline.input_period_ms()}});
  }
  nlohmann::json line = {{"timestamp", static_cast<double>(wall_clock_ns) * 1e-9}, {"sensors", sensors}};
  if (link) {
    line["input"] = {{"interface", link->input_interface},
                     {"received", link->received},
                     {"kernel_dropped", link->kernel_dropped},
                     {"error_frames", link->error_frames}};
    line["output"] = {{"interface", link->output_interface},
                      {"sent", link->sent},
                      {"send_dropped", link->send_dropped},
                      {"send_retries", link->send_retries},
                      {"queue_dropped", link->queue_dropped},
                      {"queued", link->queued}};
    line["link_transitions"] = link->link_transitions;
  }
  if (store_writer_) {
    line["store_posts"] = store_posts_;
    line["store_writes"] = store_writer_->writes();
    line["store_failures"] = store_writer_->failures();
    line["store_writes_off_writer_thread"] = store_writer_->writes_off_worker();  // the start records only
  }
  return line.dump();
}

}  // namespace anglegw::gateway
