// The sample thread's real-time settings (hal/linux/realtime.hpp) on a
// scripted process: every refusal names what is missing (the capability, the
// limit and its value, the allowed CPUs) and leaves nothing of the request in
// force (affinity, scheduling and the memory lock as they were); a full
// request is applied in order and revert_realtime() undoes it.
#include <gtest/gtest.h>
#include <sched.h>

#include <array>

#include "fakes.hpp"

namespace {

using rlg::hal::lnx::apply_realtime;
using rlg::hal::lnx::MemoryRegion;
using rlg::hal::lnx::RealtimeConfig;
using rlg::hal::lnx::SchedPolicy;
using rlg::test::FakeRealtimeOs;

RealtimeConfig full_request() {
  RealtimeConfig c;
  c.policy = SchedPolicy::Fifo;
  c.priority = 80;
  c.lock_memory = true;
  c.cpu = 1;
  c.stack_reserve_bytes = 64 * 1024;
  return c;
}

/// Nothing of a refused request is in force.
void expect_untouched(const FakeRealtimeOs& os) {
  EXPECT_EQ(os.cpus, (std::vector<int>{0, 1})) << "affinity as before";
  EXPECT_EQ(os.policy, SCHED_OTHER) << "scheduling as before";
  EXPECT_EQ(os.priority, 0);
  EXPECT_FALSE(os.locked) << "memory not left locked";
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Realtime, FullRequestIsAppliedInOrderAndRevertable) {
  FakeRealtimeOs os;
  std::array<unsigned char, 10000> state{};
  const MemoryRegion regions[] = {{state.data(), state.size()}};
  const auto r = apply_realtime(full_request(), regions, os);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(os.cpus, std::vector<int>{1});
  EXPECT_EQ(os.policy, SCHED_FIFO);
  EXPECT_EQ(os.priority, 80);
  EXPECT_TRUE(os.locked);
  EXPECT_TRUE(os.heap_reserved) << "the heap reserve is made under the lock";
  EXPECT_EQ(os.calls, (std::vector<std::string>{"set_affinity", "set_scheduler 1 80", "lock_all", "reserve_heap"}));
  EXPECT_GE(r.prefaulted_bytes, state.size() + 64 * 1024);
  EXPECT_TRUE(has(r.summary, "SCHED_FIFO priority 80")) << r.summary;
  EXPECT_TRUE(has(r.summary, "memory locked")) << r.summary;
  EXPECT_TRUE(has(r.summary, "pinned to CPU 1")) << r.summary;
  EXPECT_EQ(rlg::hal::lnx::revert_realtime(r, os), "");
  expect_untouched(os);
}

TEST(Realtime, NothingAskedChangesNothing) {
  FakeRealtimeOs os;
  const auto r = apply_realtime(RealtimeConfig{}, {}, os);
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(os.calls.empty());
  EXPECT_TRUE(has(r.summary, "SCHED_OTHER")) << r.summary;
  EXPECT_TRUE(has(r.summary, "memory not locked")) << r.summary;
  EXPECT_TRUE(has(r.summary, "CPUs 0-1")) << r.summary;
}

TEST(Realtime, SchedFifoWithoutCapSysNiceNamesTheCapabilityAndTheLimitAndUndoesThePinning) {
  FakeRealtimeOs os;
  os.set_scheduler_error = EPERM;
  os.rtprio = 10;
  const auto r = apply_realtime(full_request(), {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "realtime.policy")) << r.error;
  EXPECT_TRUE(has(r.error, "CAP_SYS_NICE")) << r.error;
  EXPECT_TRUE(has(r.error, "RLIMIT_RTPRIO >= 80 (it is 10)")) << r.error;
  EXPECT_TRUE(has(r.error, "undone: CPU affinity back to 0-1")) << r.error;
  expect_untouched(os);
  EXPECT_EQ(os.calls.back(), "set_affinity") << "the affinity restore is the last call: no lock attempted";
}

TEST(Realtime, SchedFifoRefusedWithTheCapabilityPointsAtRtGroupScheduling) {
  FakeRealtimeOs os;
  os.set_scheduler_error = EPERM;
  os.cap_sys_nice = true;
  RealtimeConfig c;
  c.policy = SchedPolicy::Fifo;
  c.priority = 50;
  const auto r = apply_realtime(c, {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "cpu.rt_runtime_us")) << r.error;
  EXPECT_TRUE(has(r.error, "nothing was applied")) << r.error;
  expect_untouched(os);
}

TEST(Realtime, MlockallOverTheLimitNamesRlimitMemlockAndUndoesSchedulingAndPinning) {
  FakeRealtimeOs os;
  os.lock_error = ENOMEM;
  os.memlock = 8ULL << 20;
  const auto r = apply_realtime(full_request(), {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "realtime.lock_memory")) << r.error;
  EXPECT_TRUE(has(r.error, "RLIMIT_MEMLOCK is 8.0 MiB (8388608 bytes)")) << r.error;
  EXPECT_TRUE(has(r.error, "CAP_IPC_LOCK")) << r.error;
  EXPECT_TRUE(has(r.error, "LimitMEMLOCK=")) << r.error;
  EXPECT_TRUE(has(r.error, "scheduling back to SCHED_OTHER")) << r.error;
  EXPECT_TRUE(has(r.error, "CPU affinity back to 0-1")) << r.error;
  expect_untouched(os);
}

TEST(Realtime, HeapReserveFailureUnlocksAgain) {
  FakeRealtimeOs os;
  os.reserve_error = ENOMEM;
  const auto r = apply_realtime(full_request(), {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "heap reserve")) << r.error;
  EXPECT_TRUE(has(r.error, "memory unlocked")) << r.error;
  expect_untouched(os);
}

TEST(Realtime, CpuOutsideTheAllowedSetIsRefusedBeforeAnything) {
  FakeRealtimeOs os;
  RealtimeConfig c = full_request();
  c.cpu = 3;
  const auto r = apply_realtime(c, {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "realtime.cpu: CPU 3 is not in the allowed set 0-1")) << r.error;
  EXPECT_TRUE(has(r.error, "nothing was applied")) << r.error;
  EXPECT_TRUE(os.calls.empty());
  expect_untouched(os);
}

TEST(Realtime, PinningRefusedByTheKernelNamesTheErrno) {
  FakeRealtimeOs os;
  os.set_affinity_error = EPERM;
  const auto r = apply_realtime(full_request(), {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "pinning to CPU 1 refused (Operation not permitted)")) << r.error;
  expect_untouched(os);
}

TEST(Realtime, PriorityOutsideTheKernelsRangeIsRefused) {
  FakeRealtimeOs os;
  RealtimeConfig c;
  c.policy = SchedPolicy::Fifo;
  c.priority = 120;
  const auto r = apply_realtime(c, {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "realtime.priority: 120 is outside the kernel's SCHED_FIFO range [1, 99]")) << r.error;
  expect_untouched(os);
}

TEST(Realtime, AnUndoThatFailsIsReportedNotHidden) {
  FakeRealtimeOs os;
  os.lock_error = EPERM;
  os.restore_scheduler_error = EPERM;
  const auto r = apply_realtime(full_request(), {}, os);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(has(r.error, "could NOT undo: scheduling back to SCHED_OTHER: Operation not permitted")) << r.error;
}

TEST(Realtime, CpuListText) {
  EXPECT_EQ(rlg::hal::lnx::cpu_list_text({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(rlg::hal::lnx::cpu_list_text({}), "(none)");
}

}  // namespace
