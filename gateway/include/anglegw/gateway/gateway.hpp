#pragma once
// The gateway: the DBCs, one SensorPipeline per configured sensor, and the calibration stores.
// It routes input frames to their pipeline and collects the frames to send; the live event loop
// (live.hpp) and the offline replay (replay.hpp) drive the same object, so nothing here knows
// whether frames come from a socket or a log.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "anglegw/calib/store_lock.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/binding.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "anglegw/protocol/command_mac.hpp"
#include "anglegw/gateway/store_writer.hpp"
#include "anglegw/gateway/write_budget.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

// Transport counters of a live run, for the --stats line.
struct LinkStats {
  std::string input_interface, output_interface;
  std::uint64_t received = 0, kernel_dropped = 0, error_frames = 0, link_transitions = 0;
  std::uint64_t sent = 0, send_dropped = 0, send_retries = 0;
  std::uint64_t queue_dropped = 0;  // oldest frames that gave way in the loop's full output queue
  std::uint64_t queued = 0;         // frames waiting for the bus now
};

class Gateway {
 public:
  using LogFunction = std::function<void(const std::string& message, bool error)>;

  // Loads the DBCs and calibration stores and builds the pipelines. `persist` false: never write
  // the stores (replay runs that must not touch a bench's store).
  [[nodiscard]] static Result<std::unique_ptr<Gateway>, Error> create(const config::GatewayConfig& config,
                                                                            LogFunction log, bool persist = true);
  ~Gateway();
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  // Once, before the first frame: writes and syncs each store's start record (a gateway holds the
  // store, no clean stop yet), so a kill -9 from then on leaves a store that says so; a store that
  // cannot take it does not trust its stored turn. The live loop calls it once its sockets are
  // open; process() and tick() call it if nobody did. Nothing is written for a gateway that never
  // got that far (an interface that does not exist).
  void start() noexcept;
  // Routes one input frame; appends what it produced to `out`. Frames for no sensor are ignored.
  // `now_ns`: the loop's clock (SensorPipeline::on_frame); a replay's frame is its own time.
  void process(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept;
  void process(const protocol::Frame& frame, OutputBuffer& out) noexcept { process(frame, frame.timestamp_ns, out); }
  // Cyclic frames due at now_ns, of every pipeline; then the answers of commands whose writes
  // finished (answer_commands).
  void tick(std::int64_t now_ns, OutputBuffer& out) noexcept;
  // The CALIB_ACKs (and effects) of authenticated commands whose freshness the store writer has
  // made durable since the last call. Lock-free and cheap: the live loop calls it after every
  // wake-up, and command_done_fd() wakes it when a write finishes.
  void answer_commands(std::int64_t now_ns, OutputBuffer& out) noexcept;
  // Whether a command waits for its write; wait_for_commands() blocks until none does (a replay,
  // which has no event loop to wake: then answer_commands()).
  [[nodiscard]] bool commands_in_flight() const noexcept;
  void wait_for_commands();
  // An eventfd that becomes readable when a command write finished (read it to reset it).
  [[nodiscard]] int command_done_fd() const noexcept { return command_done_fd_; }
  // Store writes made off the writer thread since the last install (only the start records).
  [[nodiscard]] std::uint64_t store_writes_off_writer_thread() const noexcept {
    return store_writer_ ? store_writer_->writes_off_worker() : 0;
  }
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept;
  // Posts changed state to the store writer: a command's change at once within the store's write
  // budget (WriteBudget), everything else at online_persist_interval_s; passes the writer's log
  // lines and counts on. Call after process()/tick(). Cheap when nothing changed.
  void persist(std::int64_t now_ns) noexcept;
  // The clean stop: writes everything now, with the clean-stop record, and waits, when anything
  // ran since the last flush (shutdown; the destructor does it too).
  void flush_stores();
  // SIGHUP: rebuilds the pipelines from a new configuration and the stores on disk and carries each
  // sensor's runtime state over (SensorPipeline::adopt): every changed key applies. A key that needs
  // a restart refuses the whole reload, naming it: [gateway] iface_in and iface_out (the sockets),
  // and a CAN FD output message when the output interface is classic (`output_can_fd` false). On
  // failure the running gateway is unchanged and the error is returned.
  [[nodiscard]] Result<void, Error> reload(const config::GatewayConfig& config, bool output_can_fd = true);

  void set_bus_state(BusStateValue state) noexcept;
  void add_dropped(std::size_t sensor_index, std::uint64_t frames) noexcept;

  // The input ids every pipeline listens to (for the receive filters).
  [[nodiscard]] std::vector<protocol::FrameKey> input_keys() const;
  [[nodiscard]] const std::vector<SensorPipeline>& pipelines() const { return pipelines_; }
  // Which pipeline an output frame came from (by its id), or -1.
  [[nodiscard]] int sensor_index_of_output(const protocol::Frame& frame) const noexcept;
  [[nodiscard]] const config::GatewayConfig& config() const { return config_; }
  [[nodiscard]] bool any_fd_output() const noexcept;
  // One JSON object (a line) with every counter: for --stats.
  [[nodiscard]] std::string stats_json(std::int64_t wall_clock_ns, const LinkStats* link = nullptr) const;

 private:
  Gateway() = default;
  struct Build;
  // `held`: the store locks this gateway has (a reload keeps them); with `lock_stores`, every
  // other store is locked before it is read (a store another process holds refuses the build).
  [[nodiscard]] static Result<Build, Error> build(const config::GatewayConfig& config, const LogFunction& log,
                                                  bool lock_stores, const std::vector<calib::StoreLock>& held);
  // Takes a build: its binding, pipelines and stores, a new store writer seeded with their state.
  void install(Build built);
  static SensorPipeline::CommandWrite write_command(void* context, const SensorPipeline& pipeline,
                                                   std::uint32_t freshness, bool save);
  // Before the store writer is replaced: waits for the commands in flight and keeps their outcome
  // by sensor number, for the pipelines that take over (answered by answer_commands()).
  void settle_commands_before_install();
  // The store writer's log lines, logged on this (the owner's) thread.
  void drain_store_messages() noexcept;
  void write_stores(bool clean_stop);
  void write_start_records();

  config::GatewayConfig config_;
  LogFunction log_;
  config::Binding binding_;  // the DBCs and each pipeline's roles (same order as pipelines_)
  std::vector<SensorPipeline> pipelines_;
  std::vector<std::filesystem::path> store_paths_;
  std::vector<calib::StoreLock> locks_;  // one per store while persisting: one store, one gateway
  std::vector<std::uint64_t> posted_generation_;
  std::vector<std::int64_t> last_online_post_ns_;
  std::vector<WriteBudget> command_budgets_;    // per store: command writes (≤ 1/s, ≤ 30/h)
  std::vector<WriteBudget> freshness_budgets_;  // per freshness file: accepted commands (the same)
  std::vector<std::uint64_t> command_tickets_;  // per pipeline: its command write in flight (0: none)
  std::vector<std::pair<int, bool>> carried_outcomes_;  // sensor, durable: finished under the old writer
  std::unique_ptr<protocol::CommandAuthenticator> authenticator_;  // the key's; nullptr: no key
  int command_done_fd_ = -1;
  std::int64_t now_ns_ = 0;                   // the loop time of the frame being processed
  std::unique_ptr<StoreWriter> store_writer_;
  bool persist_ = true;
  std::uint64_t store_posts_ = 0;  // states posted to the store writer (--stats store_posts)
  bool unflushed_ = false;  // frames or ticks since the last flush_stores()
  bool started_ = false;    // start() ran
};

}  // namespace anglegw::gateway
