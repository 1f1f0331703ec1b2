#include "train/launcher.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <netinet/in.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <thread>
#include <vector>

#include "core/error.h"

namespace mvpose::train {
namespace {

void split_master(const std::string& master, std::string* host, int* port) {
  const size_t colon = master.rfind(':');
  char* end = nullptr;
  const long value =
      colon == std::string::npos ? 0 : std::strtol(master.c_str() + colon + 1, &end, 10);
  if (colon == std::string::npos || colon == 0 || !end || *end != '\0' || value < 1 ||
      value > 65535)
    throw Error("--master '" + master + "': expected HOST:PORT, e.g. 10.0.0.1:29500");
  *host = master.substr(0, colon);
  *port = static_cast<int>(value);
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return fmt::format("was killed by signal {} ({})", WTERMSIG(status),
                       strsignal(WTERMSIG(status)));
  return fmt::format("ended with wait status {}", status);
}

}  // namespace

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error(std::string("--nproc: no socket for the rendezvous: ") + strerror(errno));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0;
  ::close(fd);
  if (!ok) throw Error(std::string("--nproc: no free local port: ") + strerror(errno));
  return ntohs(address.sin_port);
}

void launch_processes(const std::string& executable, const std::vector<std::string>& arguments,
                      const LaunchOptions& options) {
  if (options.nproc < 1) throw Error("--nproc must be >= 1");
  if (options.nnodes < 1) throw Error("--nnodes must be >= 1");
  if (options.node_rank < 0 || options.node_rank >= options.nnodes)
    throw Error(fmt::format("--node-rank must be in [0, {}]", options.nnodes - 1));
  if (options.nnodes > 1 && options.master.empty())
    throw Error("--nnodes > 1 needs --master HOST:PORT, the address of machine 0's rendezvous");
  std::string host = "127.0.0.1";
  int port = 0;
  if (options.master.empty())
    port = free_local_port();
  else
    split_master(options.master, &host, &port);
  const int world_size = options.nproc * options.nnodes;

  std::vector<std::string> argv_text{executable};
  argv_text.insert(argv_text.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (auto& text : argv_text) argv.push_back(text.data());
  argv.push_back(nullptr);

  spdlog::info("starting {} process(es) on this machine ({} in all), rendezvous at {}:{}",
               options.nproc, world_size, host, port);
  std::map<pid_t, int> rank_of;
  const pid_t launcher = ::getpid();
  for (int local = 0; local < options.nproc; ++local) {
    const int rank = options.node_rank * options.nproc + local;
    const pid_t child = ::fork();
    if (child < 0) {
      for (const auto& [pid, r] : rank_of) ::kill(pid, SIGKILL);
      throw Error(std::string("--nproc: fork failed: ") + strerror(errno));
    }
    if (child == 0) {
      // A process whose launcher is gone stops too.
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != launcher) ::_exit(1);
      ::setenv("RANK", std::to_string(rank).c_str(), 1);
      ::setenv("WORLD_SIZE", std::to_string(world_size).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(local).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(options.nproc).c_str(), 1);
      ::setenv("MASTER_ADDR", host.c_str(), 1);
      ::setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      ::execv(executable.c_str(), argv.data());
      std::fprintf(stderr, "rank %d: cannot run %s: %s\n", rank, executable.c_str(),
                   strerror(errno));
      ::_exit(127);
    }
    rank_of[child] = rank;
  }
  if (!options.pid_file.empty()) {
    std::ofstream out(options.pid_file);
    for (const auto& [pid, rank] : rank_of) out << rank << " " << pid << "\n";
  }

  // The processes that failed, the first one (which stopped the others) first; two can fail
  // together (a peer sees the first one's death as a broken connection), and which of them the
  // system reports first is not the order they ended in.
  std::vector<std::string> failures;
  bool stopping = false;
  const auto record = [&](pid_t pid, int status) {
    const auto found = rank_of.find(pid);
    if (found == rank_of.end()) return;
    const int rank = found->second;
    rank_of.erase(found);
    const bool succeeded = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    const bool stopped_by_us = stopping && WIFSIGNALED(status) &&
                               (WTERMSIG(status) == SIGTERM || WTERMSIG(status) == SIGKILL);
    if (!succeeded && !stopped_by_us)
      failures.push_back(fmt::format("rank {} (pid {}) {}", rank, pid, describe_status(status)));
  };
  while (!rank_of.empty()) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    record(pid, status);
    if (failures.empty() || stopping) continue;
    stopping = true;
    spdlog::error("{}; stopping the other {} process(es)", failures.front(), rank_of.size());
    for (const auto& [other, r] : rank_of) ::kill(other, SIGTERM);
    // The others get a grace period to end on their own, then SIGKILL.
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int>(options.grace_seconds * 1e3));
    while (!rank_of.empty() && std::chrono::steady_clock::now() < deadline) {
      const pid_t ended = ::waitpid(-1, &status, WNOHANG);
      if (ended > 0)
        record(ended, status);
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    for (const auto& [other, r] : rank_of) ::kill(other, SIGKILL);
  }
  if (failures.empty()) return;
  std::string all = failures.front();
  for (size_t i = 1; i < failures.size(); ++i) all += "; " + failures[i];
  throw Error("data-parallel run failed: " + all +
              "; the other processes were stopped (resume the run from its last checkpoint with "
              "--resume)");
}

}  // namespace mvpose::train
