#pragma once
// Helpers for the vcan tests: interface checks that fail loudly, shell commands, child processes.

#include <fcntl.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "anglegw/protocol/transport.hpp"
#include "test_files.hpp"

namespace anglegw::test {

inline bool interface_exists(const char* name) { return ::if_nametoindex(name) != 0; }

inline std::int64_t realtime_ns() {
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

// A per-test scratch folder.
inline std::filesystem::path scratch_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("anglegw-vcan-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A child process with stdout/stderr redirected to files; terminated (SIGTERM) when destroyed.
class Child {
 public:
  Child(std::vector<std::string> argv, const std::filesystem::path& out, const std::filesystem::path& err,
        const std::filesystem::path& cwd = {}) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out_fd, 1);
      ::dup2(err_fd, 2);
      if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      ::_exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (pid_ > 0 && !done_) {
      ::kill(pid_, SIGTERM);
      wait();
    }
  }
  [[nodiscard]] bool started() const { return pid_ > 0; }
  // Still running (not yet exited and reaped)?
  [[nodiscard]] bool running() {
    if (done_ || pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    done_ = true;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  // Exit code (128+signal when killed by a signal); after `timeout` the child is killed and the
  // test fails, so that a stuck tool never hangs the suite.
  int wait(std::chrono::milliseconds timeout = std::chrono::milliseconds(20000)) {
    if (done_) return code_;
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) break;
      if (r < 0 && errno != EINTR) return code_ = -1;
      if (std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << "child process " << pid_ << " did not exit in time: killed";
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    done_ = true;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return code_;
  }
  int terminate() {
    if (!done_) ::kill(pid_, SIGTERM);
    return wait();
  }

 private:
  pid_t pid_ = -1;
  bool done_ = false;
  int code_ = -1;
};

// Waits until `predicate` holds, polling every 10 ms, for at most `timeout`.
template <typename Predicate>
bool wait_until(Predicate predicate, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// Restores vcan0 and vcan1 (present, up, FD MTU, no qdisc) around every test and fails loudly when
// there is no vcan at all.
class VcanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!interface_exists("vcan0") || !interface_exists("vcan1")) {
      FAIL() << "vcan0/vcan1 not found: the vcan tests need virtual CAN interfaces. Run them with "
                "vcan-scripts/vcan-run.sh or vcan-scripts/uml-run.sh (User-Mode Linux), e.g.\n"
                "  cd build/ci && ../../vcan-scripts/uml-run.sh ctest -L vcan --output-on-failure";
    }
    if (::geteuid() != 0) FAIL() << "the vcan tests change interfaces with ip/tc and need root (as inside UML)";
  }
  void TearDown() override { restore(used_tc_); }

  // Call before adding a qdisc, so that TearDown removes it.
  void will_use_tc() { used_tc_ = true; }

  static bool healthy(const char* name) {
    const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, name, IFNAMSIZ - 1);
    bool ok = ::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && (ifr.ifr_flags & IFF_UP) != 0;
    ok = ok && ::ioctl(fd, SIOCGIFMTU, &ifr) == 0 && ifr.ifr_mtu == 72;
    ::close(fd);
    return ok;
  }

  // Processes are slow to start inside UML: only run ip/tc when something needs restoring.
  static void restore(bool remove_qdisc) {
    for (const char* name : {"vcan0", "vcan1"}) {
      const std::string n = name;
      if (remove_qdisc) shell("tc qdisc del dev " + n + " root 2>/dev/null");
      if (healthy(name)) continue;
      std::string command;
      if (!interface_exists(name)) command = "ip link add dev " + n + " type vcan; ";
      command += "ip link set " + n + " down; ip link set " + n + " mtu 72 && ip link set " + n + " up";
      if (shell(command) != 0) ADD_FAILURE() << "could not restore " << n << " (" << command << ")";
    }
  }

 private:
  bool used_tc_ = false;

 protected:
  static protocol::Transport open_or_fail(const protocol::TransportOptions& options) {
    auto opened = protocol::Transport::open(options);
    if (!opened) {
      ADD_FAILURE() << "Transport::open(" << options.interface << "): " << opened.error().message;
      std::abort();
    }
    return std::move(opened).value();
  }

  // Receives until `count` frames arrived or `timeout_ms` passed; returns what arrived.
  static std::vector<protocol::Frame> receive_n(protocol::Transport& transport, std::size_t count, int timeout_ms = 2000) {
    std::vector<protocol::Frame> frames;
    std::array<protocol::Frame, 64> batch{};
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (frames.size() < count) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      auto got = transport.receive_wait(batch, static_cast<int>(left.count()));
      if (!got) {
        ADD_FAILURE() << got.error().message;
        break;
      }
      frames.insert(frames.end(), batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(*got));
    }
    return frames;
  }
};

}  // namespace anglegw::test
