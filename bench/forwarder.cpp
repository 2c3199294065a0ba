// A plain read-then-write forwarder for the live comparison (bench/live_bench.sh): the gateway's
// own sockets (protocol::Transport, batched recvmmsg/sendmmsg, same options as `anglegw run`)
// from --in to --out, every frame copied unchanged, no processing.
//
//   forwarder --in vcan0 --out vcan1 [--duration S]
#include <sys/epoll.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "anglegw/protocol/transport.hpp"

using namespace anglegw::protocol;

int main(int argc, char** argv) {
  std::string in_name = "vcan0", out_name = "vcan1";
  double duration_s = 0.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--in") in_name = argv[i + 1];
    else if (a == "--out") out_name = argv[i + 1];
    else if (a == "--duration") duration_s = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: forwarder --in IF --out IF [--duration S]\n");
      return 2;
    }
  }
  TransportOptions in_opt;
  in_opt.interface = in_name;
  in_opt.receive_error_frames = false;
  TransportOptions out_opt;
  out_opt.interface = out_name;
  out_opt.receive_nothing = true;
  out_opt.receive_error_frames = false;
  auto in = Transport::open(in_opt);
  auto out = Transport::open(out_opt);
  if (!in || !out) {
    std::fprintf(stderr, "forwarder: %s\n", (!in ? in.error() : out.error()).message.c_str());
    return 3;
  }
  const int ep = epoll_create1(EPOLL_CLOEXEC);
  epoll_event ev{};
  ev.events = EPOLLIN;
  epoll_ctl(ep, EPOLL_CTL_ADD, in->fd(), &ev);
  std::array<Frame, 64> batch{};
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  std::uint64_t forwarded = 0;
  while (duration_s <= 0.0 || std::chrono::steady_clock::now() < end) {
    epoll_event got{};
    if (epoll_wait(ep, &got, 1, 200) <= 0) continue;
    for (;;) {
      auto n = in->receive_batch(batch);
      if (!n || *n == 0) break;
      auto s = out->send_batch({batch.data(), *n});
      if (s) forwarded += *s;
      if (*n < batch.size()) break;  // the queue is empty: as the gateway's loop does
    }
  }
  std::printf("{\"forwarded\":%llu,\"send_dropped\":%llu,\"kernel_dropped\":%llu}\n",
              static_cast<unsigned long long>(forwarded),
              static_cast<unsigned long long>(out->counters().send_dropped),
              static_cast<unsigned long long>(in->counters().kernel_dropped));
  return 0;
}
