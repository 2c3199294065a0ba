#pragma once
// The live loop's frames waiting for the output socket. After each batch of input and each tick
// the loop sends what waits without waiting itself (Transport::send_without_waiting): what the
// kernel refuses (ENOBUFS, EAGAIN) stays queued, in order, for the next wake-up or a retry a
// millisecond later. When the queue is full the oldest frame gives way: the caller counts it
// against its sensor (DROPPED_FRAMES, --stats). So a congested bus never stalls reception, and
// no frame is lost unseen.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "anglegw/protocol/frame.hpp"

namespace anglegw::gateway {

class OutputQueue {
 public:
  explicit OutputQueue(std::size_t capacity) : frames_(std::max<std::size_t>(capacity, 1)) {}

  // Appends `frame`. When the queue is full its oldest frame is removed first and returned through
  // `dropped` (true).
  bool push(const protocol::Frame& frame, protocol::Frame& dropped) noexcept {
    bool made_room = false;
    if (end_ - begin_ == frames_.size()) {
      dropped = frames_[begin_++];
      made_room = true;
    }
    if (end_ == frames_.size()) {  // keep the waiting frames contiguous for sendmmsg
      std::copy(frames_.begin() + static_cast<std::ptrdiff_t>(begin_), frames_.begin() + static_cast<std::ptrdiff_t>(end_),
                frames_.begin());
      end_ -= begin_;
      begin_ = 0;
    }
    frames_[end_++] = frame;
    return made_room;
  }
  // The waiting frames, oldest first.
  [[nodiscard]] std::span<const protocol::Frame> waiting() const noexcept {
    return {frames_.data() + begin_, end_ - begin_};
  }
  // The first `count` waiting frames are gone (sent or dropped).
  void remove(std::size_t count) noexcept {
    begin_ += std::min(count, end_ - begin_);
    if (begin_ == end_) begin_ = end_ = 0;
  }
  [[nodiscard]] bool empty() const noexcept { return begin_ == end_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return frames_.size(); }

 private:
  std::vector<protocol::Frame> frames_;  // allocated once
  std::size_t begin_ = 0, end_ = 0;
};

// The loop's time of each received frame, on CLOCK_MONOTONIC. Frame to frame it moves by the
// kernel's receive-time interval (CLOCK_REALTIME stamps), so neither a slow wake-up nor a bunched
// read looks like a gap and a live run equals its replay. Against the loop's clock, read once per
// received batch: a frame more than 50 ms ahead of it (more than any read latency) means the wall
// clock stepped forward, and takes the loop's time (no more than really passed); a frame before
// the previous one (a step back) takes the previous one's time; and none lags more than a second.
// A step therefore neither stops the schedules nor fakes a silence.
class FrameTimes {
 public:
  static constexpr std::int64_t kMaxLeadNs = 50'000'000;
  static constexpr std::int64_t kMaxLagNs = 1'000'000'000;

  void begin_batch(std::int64_t monotonic_now_ns) noexcept { now_ns_ = monotonic_now_ns; }
  [[nodiscard]] std::int64_t loop_time(std::int64_t rx_ns) noexcept {
    std::int64_t time_ns = started_ ? last_ns_ + (rx_ns - last_rx_ns_) : now_ns_;
    if (time_ns > now_ns_ + kMaxLeadNs) time_ns = now_ns_;
    if (started_) time_ns = std::max({time_ns, last_ns_, now_ns_ - kMaxLagNs});
    started_ = true;
    last_ns_ = time_ns;
    last_rx_ns_ = rx_ns;
    return time_ns;
  }

 private:
  std::int64_t now_ns_ = 0;
  std::int64_t last_ns_ = 0;
  std::int64_t last_rx_ns_ = 0;
  bool started_ = false;
};

}  // namespace anglegw::gateway
