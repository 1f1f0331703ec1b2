#pragma once

// The processes of a data-parallel run on this machine (`mvpose train --nproc N`): started as
// copies of this executable with the torchrun variables set (distributed.h), watched until they
// all end. When one fails or is killed, the others are stopped (SIGTERM, then SIGKILL after a
// grace period) and the launch fails naming it: a run never hangs on a dead peer.

#include <string>
#include <vector>

namespace mvpose::train {

struct LaunchOptions {
  /// Processes on this machine.
  int nproc = 1;
  /// Machines, and this one's index (0 serves the rendezvous).
  int nnodes = 1;
  int node_rank = 0;
  /// host:port of machine 0's rendezvous; empty: this machine alone, on a free local port.
  std::string master;
  /// Seconds the other processes get to stop after one failed, before SIGKILL.
  double grace_seconds = 10.0;
  /// A file that gets one line "rank pid" per process started (empty: none), for tools that
  /// watch or stop single processes.
  std::string pid_file;
};

/// A port free on this machine now (the kernel's choice for port 0), for a rendezvous that binds
/// it a moment later; throws mvpose::Error when there is none.
int free_local_port();

/// Runs `arguments` (the command line after the executable's name) in options.nproc processes
/// of the executable at `executable`, with RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE,
/// MASTER_ADDR and MASTER_PORT set; returns when all succeeded. Throws mvpose::Error naming the
/// process that failed first and how.
void launch_processes(const std::string& executable, const std::vector<std::string>& arguments,
                      const LaunchOptions& options);

}  // namespace mvpose::train
