// Latency and loss probe for the live comparison (bench/live_bench.sh): raw CAN sockets on the
// input and the output interface with SO_TIMESTAMPNS (kernel receive time) and SO_RXQ_OVFL.
// Input frames with --in-id are queued by arrival; each output frame with --out-id is paired
// with the oldest queued input (every forwarder here yields exactly one output per input, in
// order; the 4-bit E2E counter of byte 1 is checked when --check-counter is given, i.e. when the
// output is a verbatim copy). Prints one JSON line: counts, loss, p50/p99/max latency in µs.
//
//   latency_probe --in vcan0 --out vcan1 --in-id 0xA0 --out-id 0xB0 --duration S
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

namespace {

int open_socket(const char* name, std::uint32_t id) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return -1;
  can_filter filter{id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG};
  setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof filter);
  const int one = 1;
  setsockopt(s, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  setsockopt(s, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
  const int buf = 4 << 20;
  if (setsockopt(s, SOL_SOCKET, SO_RCVBUFFORCE, &buf, sizeof buf) != 0)
    setsockopt(s, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", name);
  if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) return -1;
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) return -1;
  return s;
}

struct Received {
  can_frame frame;
  std::int64_t ns;
  std::uint32_t drops;
};

bool receive(int s, Received& r) {
  iovec iov{&r.frame, sizeof r.frame};
  alignas(cmsghdr) char control[256];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  if (recvmsg(s, &msg, MSG_DONTWAIT) <= 0) return false;
  r.ns = 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
      timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      r.ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&r.drops, CMSG_DATA(c), sizeof r.drops);
    }
  }
  return true;
}

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return -1;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  std::string in_name = "vcan0", out_name = "vcan1";
  std::uint32_t in_id = 0xA0, out_id = 0xA0;
  double duration_s = 10.0;
  bool check_counter = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() { return i + 1 < argc ? argv[++i] : (std::exit(2), argv[0]); };
    if (a == "--in") in_name = next();
    else if (a == "--out") out_name = next();
    else if (a == "--in-id") in_id = static_cast<std::uint32_t>(std::strtoul(next(), nullptr, 0));
    else if (a == "--out-id") out_id = static_cast<std::uint32_t>(std::strtoul(next(), nullptr, 0));
    else if (a == "--duration") duration_s = std::atof(next());
    else if (a == "--check-counter") check_counter = true;
    else {
      std::fprintf(stderr, "usage: latency_probe --in IF --out IF --in-id ID --out-id ID --duration S [--check-counter]\n");
      return 2;
    }
  }
  const int si = open_socket(in_name.c_str(), in_id), so = open_socket(out_name.c_str(), out_id);
  if (si < 0 || so < 0) {
    std::perror("latency_probe: socket");
    return 3;
  }
  std::deque<Received> queue;
  std::vector<double> latency_us;
  latency_us.reserve(1 << 20);
  std::uint64_t in_frames = 0, out_frames = 0, unmatched = 0, counter_mismatch = 0;
  std::uint32_t in_drops = 0, out_drops = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  pollfd fds[2] = {{si, POLLIN, 0}, {so, POLLIN, 0}};
  while (std::chrono::steady_clock::now() < end) {
    if (poll(fds, 2, 100) <= 0) continue;
    Received r;
    // Drain the input first, so an output never overtakes its own input in the queue.
    while (receive(si, r)) {
      ++in_frames;
      in_drops = r.drops;
      queue.push_back(r);
    }
    while (receive(so, r)) {
      ++out_frames;
      out_drops = r.drops;
      if (queue.empty()) {
        Received late;
        while (receive(si, late)) {
          ++in_frames;
          in_drops = late.drops;
          queue.push_back(late);
        }
      }
      if (queue.empty()) {
        ++unmatched;
        continue;
      }
      const Received& i0 = queue.front();
      if (check_counter && (i0.frame.data[1] & 0x0F) != (r.frame.data[1] & 0x0F)) ++counter_mismatch;
      latency_us.push_back(static_cast<double>(r.ns - i0.ns) / 1e3);
      queue.pop_front();
    }
  }
  std::vector<double> v = latency_us;
  const double p50 = percentile(v, 0.50), p99 = percentile(v, 0.99);
  const double mx = v.empty() ? -1 : *std::max_element(v.begin(), v.end());
  std::printf(
      "{\"in\":%llu,\"out\":%llu,\"lost\":%lld,\"unmatched\":%llu,\"counter_mismatch\":%llu,\"probe_drops_in\":%u,"
      "\"probe_drops_out\":%u,\"p50_us\":%.1f,\"p99_us\":%.1f,\"max_us\":%.1f}\n",
      static_cast<unsigned long long>(in_frames), static_cast<unsigned long long>(out_frames),
      static_cast<long long>(in_frames) - static_cast<long long>(out_frames), static_cast<unsigned long long>(unmatched),
      static_cast<unsigned long long>(counter_mismatch), in_drops, out_drops, p50, p99, mx);
  close(si);
  close(so);
  return 0;
}
