#include "rlg/hal/linux/realtime.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace rlg::hal::lnx {

namespace {

constexpr int kCapIpcLock = 14;  // linux/capability.h
constexpr int kCapSysNice = 23;

std::uint64_t limit_value(int resource) {
  rlimit r{};
  if (getrlimit(resource, &r) != 0) return 0;
  return r.rlim_cur == RLIM_INFINITY ? UINT64_MAX : static_cast<std::uint64_t>(r.rlim_cur);
}

/// A "Key:   value" line of /proc/<self>/status.
std::string status_field(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) {
      std::string v = line.substr(key.size() + 1);
      v.erase(0, v.find_first_not_of(" \t"));
      return v;
    }
  }
  return {};
}

bool has_cap(int cap) {
  const std::string v = status_field("/proc/thread-self/status", "CapEff");
  if (v.empty()) return false;
  const unsigned long long bits = std::strtoull(v.c_str(), nullptr, 16);
  return ((bits >> cap) & 1ULL) != 0;
}

std::uint64_t status_kib(const std::string& key) {
  const std::string v = status_field("/proc/self/status", key);  // "23412 kB"
  return v.empty() ? 0 : 1024ULL * std::strtoull(v.c_str(), nullptr, 10);
}

class LinuxRealtimeOs final : public RealtimeOs {
 public:
  int get_affinity(std::vector<int>& cpus) override {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0) return errno;
    cpus.clear();
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
    }
    return 0;
  }
  int set_affinity(const std::vector<int>& cpus) override {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (const int c : cpus) {
      if (c < 0 || c >= CPU_SETSIZE) return EINVAL;
      CPU_SET(c, &set);
    }
    return sched_setaffinity(0, sizeof set, &set) == 0 ? 0 : errno;
  }
  int get_scheduler(int& policy, int& priority) override {
    sched_param p{};
    const int e = pthread_getschedparam(pthread_self(), &policy, &p);
    priority = p.sched_priority;
    return e;
  }
  int set_scheduler(int policy, int priority) override {
    sched_param p{};
    p.sched_priority = priority;
    return pthread_setschedparam(pthread_self(), policy, &p);
  }
  int lock_all() override { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; }
  int unlock_all() override { return munlockall() == 0 ? 0 : errno; }
  int reserve_heap(std::size_t bytes) override {
    // No trimming and no mmap'd chunks: freed memory stays in the (locked)
    // heap, and a large allocation does not map, and fault, new pages.
    if (mallopt(M_TRIM_THRESHOLD, -1) != 1 || mallopt(M_MMAP_MAX, 0) != 1) return EINVAL;
    if (bytes == 0) return 0;
    auto* p = static_cast<volatile char*>(std::malloc(bytes));
    if (p == nullptr) {
      mallopt(M_MMAP_MAX, 65536);  // glibc's defaults back
      mallopt(M_TRIM_THRESHOLD, 128 * 1024);
      return ENOMEM;
    }
    const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    for (std::size_t i = 0; i < bytes; i += page) p[i] = 0;
    std::free(const_cast<char*>(p));
    return 0;
  }
  std::uint64_t rlimit_rtprio() override { return limit_value(RLIMIT_RTPRIO); }
  std::uint64_t rlimit_memlock() override { return limit_value(RLIMIT_MEMLOCK); }
  bool has_cap_sys_nice() override { return has_cap(kCapSysNice); }
  bool has_cap_ipc_lock() override { return has_cap(kCapIpcLock); }
  std::uint64_t mapped_bytes() override { return status_kib("VmSize"); }
  std::uint64_t locked_bytes() override { return status_kib("VmLck"); }
  int sched_fifo_max() override { return sched_get_priority_max(SCHED_FIFO); }
};

std::string mib(std::uint64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return b;
}

std::string limit_text(std::uint64_t v, bool bytes) {
  if (v == UINT64_MAX) return "unlimited";
  if (!bytes) return std::to_string(v);
  return mib(v) + " (" + std::to_string(v) + " bytes)";
}

std::string policy_text(int policy, int priority) {
  switch (policy) {
    case SCHED_OTHER: return "SCHED_OTHER";
    case SCHED_BATCH: return "SCHED_BATCH";
    case SCHED_IDLE: return "SCHED_IDLE";
    case SCHED_FIFO: return "SCHED_FIFO priority " + std::to_string(priority);
    case SCHED_RR: return "SCHED_RR priority " + std::to_string(priority);
    default: return "policy " + std::to_string(policy) + " priority " + std::to_string(priority);
  }
}

/// Touch every page of [p, p + n): read and write back, so the pages are
/// mapped and dirty (a later write does not fault on a zero page either).
std::size_t touch(void* p, std::size_t n) {
  if (p == nullptr || n == 0) return 0;
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  auto* c = static_cast<volatile unsigned char*>(p);
  for (std::size_t i = 0; i < n; i += page) c[i] = c[i];
  c[n - 1] = c[n - 1];
  return n;
}

/// Grow the stack by `bytes` below this frame and touch it, so that the
/// pages are mapped when mlockall(MCL_CURRENT) locks the stack.
__attribute__((noinline)) std::size_t touch_stack(std::size_t bytes) {
  if (bytes == 0) return 0;
  auto* p = static_cast<unsigned char*>(__builtin_alloca(bytes));
  std::memset(p, 0, bytes);
  asm volatile("" : : "r"(p) : "memory");  // keep the stores
  return bytes;
}

}  // namespace

RealtimeOs& linux_realtime_os() {
  static LinuxRealtimeOs os;
  return os;
}

std::string cpu_list_text(const std::vector<int>& cpus) {
  std::vector<int> c = cpus;
  std::sort(c.begin(), c.end());
  std::string out;
  for (std::size_t i = 0; i < c.size();) {
    std::size_t j = i;
    while (j + 1 < c.size() && c[j + 1] == c[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(c[i]);
    if (j > i) {
      out += '-';  // (not "-" + to_string(): GCC 12's -Wrestrict false positive)
      out += std::to_string(c[j]);
    }
    i = j + 1;
  }
  return out.empty() ? "(none)" : out;
}

std::string scheduling_text(RealtimeOs& os) {
  int policy = 0, prio = 0;
  if (os.get_scheduler(policy, prio) != 0) return "(scheduling unknown)";
  return policy_text(policy, prio);
}

RealtimeResult apply_realtime(const RealtimeConfig& cfg, std::span<const MemoryRegion> prefault, RealtimeOs& os) {
  RealtimeResult res;
  // What has been applied, to undo in reverse order on a refusal.
  bool affinity_set = false, sched_set = false, locked = false;
  std::vector<int> old_cpus;
  int old_policy = SCHED_OTHER, old_prio = 0;
  auto refuse = [&](std::string what) {
    std::vector<std::string> undone, failed;
    if (locked) {
      const int e = os.unlock_all();
      (e == 0 ? undone : failed).push_back("memory unlocked" + (e == 0 ? std::string() : std::string(": ") + std::strerror(e)));
    }
    if (sched_set) {
      const int e = os.set_scheduler(old_policy, old_prio);
      (e == 0 ? undone : failed)
          .push_back("scheduling back to " + policy_text(old_policy, old_prio) + (e == 0 ? std::string() : std::string(": ") + std::strerror(e)));
    }
    if (affinity_set) {
      const int e = os.set_affinity(old_cpus);
      (e == 0 ? undone : failed)
          .push_back("CPU affinity back to " + cpu_list_text(old_cpus) + (e == 0 ? std::string() : std::string(": ") + std::strerror(e)));
    }
    std::string tail;
    if (undone.empty() && failed.empty()) {
      tail = "; nothing was applied";
    } else {
      auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
        return s;
      };
      if (!undone.empty()) tail += "; undone: " + join(undone);
      if (!failed.empty()) tail += "; could NOT undo: " + join(failed);
    }
    res.ok = false;
    res.error = std::move(what) + tail;
    return res;
  };

  // ---- 1. CPU affinity ----
  if (cfg.cpu >= 0) {
    if (const int e = os.get_affinity(old_cpus); e != 0) {
      return refuse("realtime.cpu: reading the CPU affinity failed (" + std::string(std::strerror(e)) + ")");
    }
    if (std::find(old_cpus.begin(), old_cpus.end(), cfg.cpu) == old_cpus.end()) {
      return refuse("realtime.cpu: CPU " + std::to_string(cfg.cpu) + " is not in the allowed set " + cpu_list_text(old_cpus) +
                    " of this thread (limited by the machine, the cgroup's cpuset, taskset or the unit's CPUAffinity=)");
    }
    if (const int e = os.set_affinity({cfg.cpu}); e != 0) {
      return refuse("realtime.cpu: pinning to CPU " + std::to_string(cfg.cpu) + " refused (" + std::strerror(e) + ")");
    }
    affinity_set = true;
  }

  // ---- 2. scheduling ----
  if (cfg.policy == SchedPolicy::Fifo) {
    if (const int e = os.get_scheduler(old_policy, old_prio); e != 0) {
      return refuse("realtime.policy: reading the scheduling policy failed (" + std::string(std::strerror(e)) + ")");
    }
    const int max = os.sched_fifo_max();
    if (cfg.priority < 1 || (max > 0 && cfg.priority > max)) {
      return refuse("realtime.priority: " + std::to_string(cfg.priority) + " is outside the kernel's SCHED_FIFO range [1, " +
                    std::to_string(max) + "]");
    }
    if (const int e = os.set_scheduler(SCHED_FIFO, cfg.priority); e != 0) {
      std::string why = "realtime.policy: SCHED_FIFO priority " + std::to_string(cfg.priority) + " refused (" + std::strerror(e) + ")";
      if (e == EPERM) {
        const std::uint64_t rt = os.rlimit_rtprio();
        if (os.has_cap_sys_nice()) {
          why += ": the process has CAP_SYS_NICE, so the kernel's real-time group scheduling gives its cgroup no "
                 "run time (cpu.rt_runtime_us = 0)";
        } else {
          why += ": it needs CAP_SYS_NICE (the process does not have it) or RLIMIT_RTPRIO >= " + std::to_string(cfg.priority) +
                 " (it is " + limit_text(rt, false) +
                 "); run as root, or give the unit CPUSchedulingPolicy=fifo, LimitRTPRIO= or AmbientCapabilities=CAP_SYS_NICE; "
                 "or set realtime.policy to \"other\"";
        }
      }
      return refuse(std::move(why));
    }
    sched_set = true;
  }

  // ---- 3. memory: prefault, then lock current and future pages ----
  if (cfg.lock_memory) {
    for (const MemoryRegion& r : prefault) res.prefaulted_bytes += touch(r.data, r.bytes);
    res.prefaulted_bytes += touch_stack(cfg.stack_reserve_bytes);
    if (const int e = os.lock_all(); e != 0) {
      std::string why = "realtime.lock_memory: mlockall(MCL_CURRENT | MCL_FUTURE) refused (" + std::string(std::strerror(e)) + ")";
      const std::uint64_t lim = os.rlimit_memlock();
      if (!os.has_cap_ipc_lock()) {
        why += ": the process maps " + mib(os.mapped_bytes()) + ", RLIMIT_MEMLOCK is " + limit_text(lim, true) +
               " and it does not have CAP_IPC_LOCK; raise the limit (the unit's LimitMEMLOCK=, ulimit -l) or grant "
               "CAP_IPC_LOCK, or set realtime.lock_memory to false";
      } else {
        why += ": the process has CAP_IPC_LOCK, so the memory itself ran short (it maps " + mib(os.mapped_bytes()) + ")";
      }
      return refuse(std::move(why));
    }
    locked = true;
    if (const int e = os.reserve_heap(cfg.heap_reserve_bytes); e != 0) {
      return refuse("realtime.lock_memory: a locked heap reserve of " + mib(cfg.heap_reserve_bytes) + " could not be made (" +
                    std::strerror(e) + "): RLIMIT_MEMLOCK is " + limit_text(os.rlimit_memlock(), true) + ", " +
                    mib(os.locked_bytes()) + " locked");
    }
    res.prefaulted_bytes += cfg.heap_reserve_bytes;
  }

  res.ok = true;
  res.affinity_set = affinity_set;
  res.sched_set = sched_set;
  res.locked = locked;
  res.old_cpus = old_cpus;
  res.old_policy = old_policy;
  res.old_priority = old_prio;
  res.summary = scheduling_text(os);
  if (cfg.policy == SchedPolicy::Other) res.summary += " (realtime.policy \"other\": as started)";
  res.summary += cfg.lock_memory ? ", memory locked (" + mib(os.locked_bytes()) + " locked, " + mib(res.prefaulted_bytes) + " prefaulted)"
                                 : ", memory not locked";
  if (cfg.cpu >= 0) {
    res.summary += ", pinned to CPU " + std::to_string(cfg.cpu);
  } else {
    std::vector<int> cpus;
    if (os.get_affinity(cpus) == 0) res.summary += ", CPUs " + cpu_list_text(cpus);
  }
  return res;
}

std::string revert_realtime(const RealtimeResult& a, RealtimeOs& os) {
  if (!a.ok) return {};
  std::string failed;
  auto note = [&](int e, const std::string& what) {
    if (e != 0) failed += (failed.empty() ? "" : ", ") + what + ": " + std::strerror(e);
  };
  if (a.locked) note(os.unlock_all(), "munlockall");
  if (a.sched_set) note(os.set_scheduler(a.old_policy, a.old_priority), "scheduling back to " + policy_text(a.old_policy, a.old_priority));
  if (a.affinity_set) note(os.set_affinity(a.old_cpus), "CPU affinity back to " + cpu_list_text(a.old_cpus));
  return failed;
}

}  // namespace rlg::hal::lnx
