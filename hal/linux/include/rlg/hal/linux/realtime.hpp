// Real-time settings of the Linux board's sample thread: SCHED_FIFO with a
// priority, memory prefaulted and locked (mlockall of current and future
// pages), and the thread pinned to one CPU.
//
// apply_realtime() applies what a RealtimeConfig asks for to the calling
// thread, in this order: CPU affinity, the scheduling policy, then the
// memory (the given regions and a stack reserve touched page by page, then
// mlockall(MCL_CURRENT | MCL_FUTURE), then a heap reserve grown under the
// lock; malloc is told never to trim it nor to mmap chunks). It is
// all or nothing: when one step is refused, the steps already taken are
// undone in reverse order (the old affinity mask and scheduling restored,
// munlockall()) and the result names what was missing: CAP_SYS_NICE and
// RLIMIT_RTPRIO for SCHED_FIFO, RLIMIT_MEMLOCK with its value (and the
// process's mapped size) for mlockall, the allowed CPU set for the
// affinity. The operating system sits behind RealtimeOs so that the tests
// script every refusal; linux_realtime_os() is the real one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace rlg::hal::lnx {

enum class SchedPolicy : std::uint8_t {
  Other,  ///< no real-time request: the thread keeps the policy it was started with
  Fifo,   ///< SCHED_FIFO at RealtimeConfig::priority
};

struct RealtimeConfig {
  SchedPolicy policy = SchedPolicy::Other;
  int priority = 0;          ///< SCHED_FIFO priority, 1..99 (0 with Other)
  bool lock_memory = false;  ///< prefault, then mlockall(MCL_CURRENT | MCL_FUTURE)
  int cpu = -1;              ///< pin the thread to this CPU; -1: leave the affinity alone
  std::size_t stack_reserve_bytes = 256 * 1024;  ///< stack touched below the caller's frame before locking
  std::size_t heap_reserve_bytes = 4 * 1024 * 1024;  ///< heap grown, touched and kept (malloc never trims it)
};

/// Memory the thread will use while sampling (pipeline state, buffers):
/// every page is touched before mlockall so none faults later.
struct MemoryRegion {
  void* data = nullptr;
  std::size_t bytes = 0;
};

/// The system calls apply_realtime() makes, on the calling thread.
/// Each returns 0 or a positive errno.
class RealtimeOs {
 public:
  virtual ~RealtimeOs() = default;
  virtual int get_affinity(std::vector<int>& cpus) = 0;          ///< the thread's allowed CPUs
  virtual int set_affinity(const std::vector<int>& cpus) = 0;
  virtual int get_scheduler(int& policy, int& priority) = 0;     ///< SCHED_* constants of <sched.h>
  virtual int set_scheduler(int policy, int priority) = 0;
  virtual int lock_all() = 0;                                    ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  virtual int unlock_all() = 0;                                  ///< munlockall()
  /// Keep the heap: no trimming, no mmap'd chunks (their pages would fault
  /// on every new allocation), then grow it by `bytes` and touch it.
  virtual int reserve_heap(std::size_t bytes) = 0;
  /// Soft limits, RLIM_INFINITY as UINT64_MAX.
  virtual std::uint64_t rlimit_rtprio() = 0;
  virtual std::uint64_t rlimit_memlock() = 0;
  virtual bool has_cap_sys_nice() = 0;
  virtual bool has_cap_ipc_lock() = 0;
  virtual std::uint64_t mapped_bytes() = 0;  ///< the process's mapped size (VmSize), 0 when unknown
  virtual std::uint64_t locked_bytes() = 0;  ///< its locked size (VmLck)
  virtual int sched_fifo_max() = 0;          ///< sched_get_priority_max(SCHED_FIFO)
};

RealtimeOs& linux_realtime_os();

struct RealtimeResult {
  bool ok = false;
  /// What was refused and why, with the field to change ("realtime.priority:
  /// SCHED_FIFO priority 80 refused (Operation not permitted): ..."), and
  /// what was undone. Empty when ok.
  std::string error;
  /// One line of what is in force ("SCHED_FIFO priority 80, memory locked
  /// (23.1 MiB), CPU 1"), also when nothing was asked.
  std::string summary;
  std::size_t prefaulted_bytes = 0;
  /// What revert_realtime() undoes (set only when ok).
  bool affinity_set = false, sched_set = false, locked = false;
  std::vector<int> old_cpus;
  int old_policy = 0, old_priority = 0;
};

/// Apply `cfg` to the calling thread (and, for the memory, the process):
/// all of it or, when a step is refused, none of it.
RealtimeResult apply_realtime(const RealtimeConfig& cfg, std::span<const MemoryRegion> prefault,
                              RealtimeOs& os = linux_realtime_os());

/// Undo what a successful apply_realtime() did, on the same thread:
/// munlockall(), the old scheduling, the old affinity (malloc's settings
/// stay). Returns "" or what could not be undone. For programs that go on
/// after the sampling (the tests, the load test between its two modes).
std::string revert_realtime(const RealtimeResult& applied, RealtimeOs& os = linux_realtime_os());

/// The scheduling policy of the calling thread as text ("SCHED_OTHER",
/// "SCHED_FIFO priority 80").
std::string scheduling_text(RealtimeOs& os = linux_realtime_os());

/// "0-1", "0,2-3": a CPU list as the kernel writes one.
std::string cpu_list_text(const std::vector<int>& cpus);

}  // namespace rlg::hal::lnx
