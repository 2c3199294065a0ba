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

// The loop's time of each received frame. The loop reads CLOCK_MONOTONIC once per batch it
// receives; the batch's newest frame counts as received then, and every other frame keeps its
// kernel receive-time distance to it (bunched deliveries keep their spacing). The result is never
// later than the read and never before the previous frame, so a wall-clock step between two frames
// of one batch cannot move loop time backwards or ahead of now.
class FrameTimes {
 public:
  void begin_batch(std::int64_t now_ns, std::int64_t newest_rx_ns) noexcept {
    now_ns_ = now_ns;
    offset_ns_ = now_ns - newest_rx_ns;
  }
  [[nodiscard]] std::int64_t loop_time(std::int64_t rx_ns) noexcept {
    last_ns_ = std::clamp(rx_ns + offset_ns_, std::min(last_ns_, now_ns_), now_ns_);
    return last_ns_;
  }

 private:
  std::int64_t now_ns_ = 0;
  std::int64_t offset_ns_ = 0;
  std::int64_t last_ns_ = 0;
};

}  // namespace anglegw::gateway
