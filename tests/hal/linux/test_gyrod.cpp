// rlg-gyrod's loop on fakes: the simulator behind the fake front end, a
// fake DRDY line, a fake CAN port and a fake clock. What goes on the bus,
// decoded with the protocol's own assembler, equals an in-process run bit
// for bit; an overrun and an interface outage are flagged, counted and
// reported in the node status frame; SIGTERM flushes the queue; start-up
// failures give their exit codes.
#include <gtest/gtest.h>
#include <sched.h>

#include <fstream>
#include <memory>
#include <sstream>

#include "daemon.hpp"
#include "fakes.hpp"
#include "fw_record.hpp"
#include "records.hpp"
#include "rlg/fw/can_protocol.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/hal/sim/adc_source.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace {

using namespace rlg::gyrod;
using namespace std::chrono_literals;
namespace can = rlg::fw::can;
using rlg::test::FakeCanPort;
using rlg::test::FakeClock;
using rlg::test::FakeDrdyBackend;
using rlg::test::FakeFrontEnd;

rlg::sim::Scenario paper(double seconds) {
  std::filesystem::path base;
  nlohmann::json doc = rlg::sim::scenario_document("paper", &base);
  doc["duration_s"] = seconds;
  return rlg::sim::parse_scenario(doc, base);
}

GyrodConfig base_config() {
  GyrodConfig c;
  c.can_interface = "vcan0";
  c.output_rate_hz = 100;
  c.exit_at_end = true;
  c.stats_interval_s = 0.5;
  return c;
}

struct Outcome {
  int rc = -1;
  RunSummary summary;
  std::vector<std::string> log;
  std::vector<rlg::fw::OutputRecord> bus_records;  ///< reassembled from the frames sent
  std::vector<can::NodeStatus> statuses;
  std::vector<can::Frame> sent;
  bool log_has(const std::string& s) const {
    for (const auto& l : log) {
      if (l.find(s) != std::string::npos) return true;
    }
    return false;
  }
};

struct Rig {
  rlg::sim::Simulator sim;
  FakeClock clock;
  FakeFrontEnd fe;
  FakeDrdyBackend* drdy_backend = nullptr;
  rlg::hal::lnx::DataReady drdy;
  FakeCanPort port;
  std::atomic<bool> stop{false};
  std::function<void(Rig&)> on_send;   ///< called before each frame is sent
  std::function<void(Rig&)> on_block;  ///< called when the front end closes a block
  rlg::hal::lnx::RealtimeOs* rt_os = nullptr;  ///< null: the real system calls

  explicit Rig(const rlg::sim::Scenario& s)
      : sim(s),
        fe([this](std::uint64_t, std::span<std::int16_t> out) {
          if (on_block) on_block(*this);
          sim.generate(out);
        }),
        drdy(backend(this), {}, clock) {
    fe.total_pairs = static_cast<std::uint64_t>(sim.total_samples());
  }
  static std::unique_ptr<rlg::hal::lnx::GpioEdgeBackend> backend(Rig* r) {
    auto b = std::make_unique<FakeDrdyBackend>(r->fe, r->clock);
    r->drdy_backend = b.get();
    return b;
  }

  Outcome run(const GyrodConfig& cfg) {
    Outcome out;
    Logger log([&out](Priority p, const std::string& line) { out.log.push_back(std::to_string(static_cast<int>(p)) + " " + line); });
    Devices dev{fe, drdy, port, clock, rt_os, {}};
    const std::function<int(const can::Frame&)> user = port.send_result;
    port.send_result = [&, user](const can::Frame& f) {
      if (on_send) on_send(*this);
      return user ? user(f) : 0;
    };
    out.rc = run_daemon(cfg, pipeline_config(cfg), dev, log, stop, &out.summary);
    can::RecordAssembler a;
    for (const auto& f : port.sent) {
      rlg::fw::OutputRecord r;
      if (can::feed(a, f, r) == can::FeedResult::Complete) out.bus_records.push_back(r);
      can::NodeStatus s;
      if (f.id == can::kIdNodeStatus && can::unpack_node_status(f, s)) out.statuses.push_back(s);
    }
    out.sent = port.sent;
    return out;
  }
};

std::vector<rlg::fw::OutputRecord> run_direct(const rlg::sim::Scenario& s, const GyrodConfig& cfg) {
  rlg::hal::SimAdcSource src(s);
  std::vector<rlg::fw::OutputRecord> v;
  auto st = std::make_unique<rlg::fw::PipelineState>();
  EXPECT_EQ(rlg::fw::pipeline_init(*st, pipeline_config(cfg),
                                   rlg::fw::RecordSink{[](void* ctx, const rlg::fw::OutputRecord& r) {
                                     static_cast<std::vector<rlg::fw::OutputRecord>*>(ctx)->push_back(r);
                                   }, &v}),
            rlg::fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * rlg::fw::kMaxBlockSamples);
  EXPECT_EQ(rlg::hal::run_blocks(src, *st, buf).status, rlg::fw::Status::Ok);
  return v;
}

/// Bit for bit, as the bus carries it (classic frames hold X, Y, Z, G as
/// int48: the paper gyro's values fit, so nothing is saturated).
void expect_same(const rlg::fw::OutputRecord& bus, const rlg::fw::OutputRecord& fw, const std::string& what) {
  EXPECT_EQ(bus.sequence, fw.sequence) << what;
  EXPECT_EQ(bus.end_sample, fw.end_sample) << what;
  EXPECT_EQ(bus.x_q24, fw.x_q24) << what;
  EXPECT_EQ(bus.y_q16, fw.y_q16) << what;
  EXPECT_EQ(bus.z_q16, fw.z_q16) << what;
  EXPECT_EQ(bus.g_q24, fw.g_q24) << what;
  EXPECT_EQ(bus.status, fw.status) << what;
  EXPECT_EQ(bus.crossings, fw.crossings) << what;
}

TEST(Gyrod, RecordsOnTheBusEqualAnInProcessRunBitForBit) {
  const rlg::sim::Scenario s = paper(1.5);
  GyrodConfig cfg = base_config();
  cfg.records = ::testing::TempDir() + "gyrod_records.csv";
  const auto direct = run_direct(s, cfg);
  ASSERT_GE(direct.size(), 140U);
  Rig rig(s);
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  ASSERT_EQ(run.bus_records.size(), direct.size());
  for (std::size_t i = 0; i < direct.size(); ++i) expect_same(run.bus_records[i], direct[i], "record " + std::to_string(i));
  // Seven record frames and a NODE_STATUS per record, nothing else.
  EXPECT_EQ(run.sent.size(), 8 * direct.size());
  ASSERT_EQ(run.statuses.size(), direct.size());
  EXPECT_EQ(run.statuses.back().records_dropped, 0);
  EXPECT_EQ(run.statuses.back().adc_lost_blocks, 0);
  EXPECT_EQ(run.statuses.back().flags & can::node_flags::kBusRecovered, 0);
  EXPECT_EQ(run.summary.adc.lost_blocks + run.summary.adc.crc_errors + run.summary.adc.sample_gaps, 0U);
  EXPECT_EQ(run.summary.can_dropped_records + run.summary.can_dropped_frames, 0U);
  EXPECT_TRUE(run.log_has("stopped (end of data)")) << "why it stopped";
  // The CSV is rlg-run's: the same lines, and the project's reader takes it.
  const rlg::host::RecordsFile rf = rlg::host::read_records(cfg.records);
  ASSERT_EQ(rf.records.size(), direct.size());
  EXPECT_EQ(rf.sample_rate_hz.value_or(0), 2e6);
  EXPECT_EQ(rf.output_rate_hz.value_or(0), 100);
  std::ifstream in(cfg.records);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  ASSERT_EQ(lines.size(), direct.size() + 1);
  EXPECT_EQ(lines[0], rlg::host::kRecordsHeader);
  for (std::size_t i = 0; i < direct.size(); ++i) {
    EXPECT_EQ(lines[i + 1], rlg::host::record_line(rlg::host::from_firmware(direct[i], 2e6))) << i;
  }
}

TEST(Gyrod, CanFdCarriesTheSameRecords) {
  const rlg::sim::Scenario s = paper(0.6);
  GyrodConfig cfg = base_config();
  cfg.can_fd = true;
  const auto direct = run_direct(s, cfg);
  Rig rig(s);
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_TRUE(rig.port.fd_requested);
  ASSERT_EQ(run.bus_records.size(), direct.size());
  for (std::size_t i = 0; i < direct.size(); ++i) expect_same(run.bus_records[i], direct[i], "record " + std::to_string(i));
  EXPECT_EQ(run.sent.size(), 2 * direct.size()) << "one FD record frame and a NODE_STATUS";
  EXPECT_EQ(run.sent.front().flags & can::kFlagFd, can::kFlagFd);
  EXPECT_EQ(run.statuses.back().flags & can::node_flags::kFdFrames, can::node_flags::kFdFrames);
}

TEST(Gyrod, OverrunIsFlaggedAndReportedInTheNodeStatus) {
  const rlg::sim::Scenario s = paper(1.5);
  GyrodConfig cfg = base_config();
  Rig rig(s);
  bool injected = false;
  rig.on_block = [&](Rig& r) {
    if (!injected && r.fe.sample_index >= 2'000'000) {
      r.fe.drop_next_blocks = 2;
      injected = true;
    }
  };
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  ASSERT_TRUE(injected);
  EXPECT_EQ(run.summary.adc.lost_blocks, 2U);
  EXPECT_EQ(run.statuses.back().adc_lost_blocks, 2);
  int flagged = 0;
  for (const auto& r : run.bus_records) flagged += (r.status & rlg::fw::status_bits::kSampleGap) ? 1 : 0;
  EXPECT_GE(flagged, 1);
  EXPECT_LE(flagged, 2);
  for (std::size_t i = 1; i < run.bus_records.size(); ++i) EXPECT_EQ(run.bus_records[i].sequence, run.bus_records[i - 1].sequence + 1);
  EXPECT_TRUE(run.log_has("2 block(s) lost")) << "the operator is told";
}

/// ip link set vcan0 down from `from` to `until` of stream time.
void interface_down(Rig& rig, std::chrono::milliseconds from, std::chrono::milliseconds until) {
  const auto t0 = rig.clock.now();
  rig.port.send_result = [&rig, t0, from, until](const can::Frame&) {
    const auto t = rig.clock.now() - t0;
    return t >= from && t < until ? ENETDOWN : 0;
  };
}

TEST(Gyrod, InterfaceDownForLessThanTheQueueLosesNoRecord) {
  const rlg::sim::Scenario s = paper(2.0);
  GyrodConfig cfg = base_config();
  const auto direct = run_direct(s, cfg);
  Rig rig(s);
  interface_down(rig, 500ms, 1200ms);  // 70 records wait
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_EQ(run.summary.can.netdown, 1U);
  EXPECT_EQ(run.summary.can.recoveries, 1U);
  EXPECT_EQ(run.summary.can_dropped_records, 0U);
  ASSERT_EQ(run.bus_records.size(), direct.size()) << "every record reached the bus";
  for (std::size_t i = 0; i < direct.size(); ++i) expect_same(run.bus_records[i], direct[i], "record " + std::to_string(i));
  EXPECT_EQ(run.statuses.back().flags & can::node_flags::kBusRecovered, can::node_flags::kBusRecovered);
  EXPECT_TRUE(run.log_has("CAN vcan0 down"));
  EXPECT_TRUE(run.log_has("CAN vcan0 is back up"));
  EXPECT_FALSE(run.log_has("CAN transmit queue full"));
}

TEST(Gyrod, InterfaceDownForLongerDropsWholeRecordsCountsFlagsAndNamesThem) {
  const rlg::sim::Scenario s = paper(3.0);
  GyrodConfig cfg = base_config();
  cfg.output_rate_hz = 1000;
  const auto direct = run_direct(s, cfg);
  Rig rig(s);
  interface_down(rig, 500ms, 2000ms);  // at 1000 records/s: 1,500 records for a queue of 1,024
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_EQ(run.summary.can.recoveries, 1U);
  const std::uint64_t dropped = run.summary.can_dropped_records;
  RecordProperty("records_dropped", static_cast<int>(dropped));
  // The link probes every 10, 20, 40, ... 200 ms: back within 0.2 s of the interface.
  EXPECT_GE(dropped, 1500U - 1024U - 2U);
  EXPECT_LE(dropped, 1500U - 1024U + 202U);
  // Every record made is on the bus or dropped whole; what arrived is
  // bit-exact but the flag; the gap is one run, and the daemon names it.
  ASSERT_EQ(run.bus_records.size() + dropped, direct.size());
  std::size_t flagged = 0;
  for (std::size_t i = 0; i < run.bus_records.size(); ++i) {
    rlg::fw::OutputRecord r = run.bus_records[i];
    const bool after_gap = i > 0 && r.sequence != run.bus_records[i - 1].sequence + 1;
    EXPECT_EQ(after_gap, (r.status & rlg::fw::status_bits::kCanRecordsDropped) != 0) << r.sequence;
    if (after_gap) {
      ++flagged;
      const std::uint32_t first = run.bus_records[i - 1].sequence + 1, last = r.sequence - 1;
      EXPECT_EQ(last - first + 1, dropped);
      EXPECT_TRUE(run.log_has(fmt::format("CAN transmit queue full: records {}..{} ({}) dropped; record {} carries "
                                          "can_records_dropped",
                                          first, last, dropped, r.sequence)));
    }
    r.status &= ~rlg::fw::status_bits::kCanRecordsDropped;
    expect_same(r, direct[r.sequence], "record " + std::to_string(r.sequence));
  }
  EXPECT_EQ(flagged, 1U);
  EXPECT_EQ(run.statuses.back().records_dropped, dropped) << "counted in NODE_STATUS";
  EXPECT_EQ(run.sent.size() + run.summary.can_queued_at_exit, 8 * (direct.size() - dropped));
}

TEST(Gyrod, SigtermFlushesTheQueueAndExitsZero) {
  const rlg::sim::Scenario s = paper(3.0);
  GyrodConfig cfg = base_config();
  cfg.exit_at_end = false;
  Rig rig(s);
  // A bus that takes one frame per 60 us: frames queue behind ENOBUFS; the
  // signal comes at 0.5 s while a record's frames are still queued.
  auto next_ok = rig.clock.now();
  rig.port.send_result = [&](const can::Frame&) {
    if (rig.clock.now() < next_ok) return ENOBUFS;
    next_ok = rig.clock.now() + 60us;
    return 0;
  };
  const auto t0 = rig.clock.now();
  std::uint64_t sends_after_signal = 0;
  rig.on_send = [&](Rig& r) {
    if (r.stop) ++sends_after_signal;
    if (!r.stop && r.clock.now() - t0 >= 500ms) r.stop = true;
  };
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_GE(sends_after_signal, 6U) << "the rest of the record being sent went out during the flush";
  EXPECT_TRUE(run.log_has("stopped (SIGTERM/SIGINT)"));
  EXPECT_FALSE(rig.fe.running()) << "sampling stopped (CTRL = 0)";
  EXPECT_LT(rig.fe.sample_index, 1'100'000U) << "stopped within a block of the signal";
  EXPECT_GE(run.summary.records, 49U);
  EXPECT_TRUE(run.summary.flushed);
  EXPECT_EQ(run.summary.can_queued_at_exit, 0U);
  EXPECT_EQ(run.sent.size(), 8 * run.summary.records) << "every record made went out, the last ones during the flush";
  EXPECT_GT(run.summary.can.enobufs, 0U);
}

TEST(Gyrod, StartUpFailuresHaveTheirExitCodes) {
  const rlg::sim::Scenario s = paper(0.1);
  {
    Rig rig(s);
    rig.fe.bits = 16;
    const Outcome run = rig.run(base_config());
    EXPECT_EQ(run.rc, kExitDevice);
    EXPECT_TRUE(run.log_has("3 ADC front end on /dev/spidev0.0: front end says BITS = 16, the configuration 14"));
  }
  {
    Rig rig(s);
    rig.port.open_result = [](const std::string&) { return ENODEV; };
    const Outcome run = rig.run(base_config());
    EXPECT_EQ(run.rc, kExitDevice);
    EXPECT_TRUE(run.log_has("3 CAN: fake open of vcan0 failed"));
  }
  {
    Rig rig(s);
    GyrodConfig cfg = base_config();
    cfg.records = "/nonexistent-folder/records.csv";
    const Outcome run = rig.run(cfg);
    EXPECT_EQ(run.rc, kExitFailure);
    EXPECT_TRUE(run.log_has("records file: /nonexistent-folder/records.csv: cannot open for writing: No such file or directory"));
  }
  {
    // SPI failing for good while running: exit 4 after 2 s.
    Rig rig(s);
    rig.fe.total_pairs = ~0ULL;
    GyrodConfig cfg = base_config();
    cfg.exit_at_end = false;
    struct Failing : rlg::hal::lnx::SpiBus {
      FakeFrontEnd& fe;
      FakeClock& clock;
      Failing(FakeFrontEnd& f, FakeClock& c) : fe(f), clock(c) {}
      int transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override { return fe.transfer(tx, rx); }
      int command_then_read(std::span<const std::uint8_t> c, std::span<std::uint8_t> rx) override {
        if (fe.sample_index <= 100'000) return fe.command_then_read(c, rx);
        clock.advance(100us);  // a failing ioctl takes time too
        return EIO;
      }
      std::size_t max_message_bytes() const override { return 0; }
    } failing(rig.fe, rig.clock);
    Outcome out;
    Logger log([&out](Priority p, const std::string& line) { out.log.push_back(std::to_string(static_cast<int>(p)) + " " + line); });
    Devices dev{failing, rig.drdy, rig.port, rig.clock, nullptr, {}};
    const auto t0 = rig.clock.now();
    const int rc = run_daemon(cfg, pipeline_config(cfg), dev, log, rig.stop, &out.summary);
    EXPECT_EQ(rc, kExitDeviceLost);
    EXPECT_TRUE(out.log_has("3 ADC: SPI messages failing for 2 s (block read: Input/output error): giving up"));
    EXPECT_LT(rig.clock.now() - t0, 2200ms);
  }
}

TEST(Gyrod, CommandsFromTheBusAreAnsweredAndApplied) {
  const rlg::sim::Scenario s = paper(1.0);
  GyrodConfig cfg = base_config();
  Rig rig(s);
  // a and b staged and applied, then a command with a bad CRC.
  can::Command set_a{can::Opcode::SetA, 1, 1'000'000, 0, 0, 0};
  can::Command set_b{can::Opcode::SetB, 2, -2'000'000, 0, 0, 0};
  can::Command apply{can::Opcode::ApplyAb, 3, 0, 1, 0, 0};
  for (const auto& c : {set_a, set_b, apply}) {
    rlg::hal::lnx::CanRx rx;
    rx.frame = can::make_command(c);
    rig.port.rx.push_back(rx);
  }
  rlg::hal::lnx::CanRx bad;
  bad.frame = can::make_command(can::Command{can::Opcode::QueryStatus, 4, 0, 0, 0, 0});
  bad.frame.data[7] ^= 0xFF;
  rig.port.rx.push_back(bad);
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_EQ(run.summary.commands_accepted, 3U);
  EXPECT_EQ(run.summary.commands_refused, 1U);
  std::vector<can::Ack> acks;
  for (const auto& f : run.sent) {
    can::Ack a;
    if (f.id == can::kIdAck && can::unpack_ack(f, a)) acks.push_back(a);
  }
  ASSERT_EQ(acks.size(), 4U);
  EXPECT_EQ(acks[2].counter, 3);
  EXPECT_EQ(acks[2].result, can::Refusal::None);
  EXPECT_EQ(acks[3].result, can::Refusal::BadCrc);
  EXPECT_TRUE(run.log_has("refused: "));
  // From the apply on, G = X - a Y - b Z with the new a, b.
  ASSERT_FALSE(run.bus_records.empty());
  const auto& last = run.bus_records.back();
  EXPECT_NE(last.g_q24, last.x_q24);
  EXPECT_EQ(run.statuses.back().flags & can::node_flags::kCompensationOn, can::node_flags::kCompensationOn);
}

}  // namespace

namespace rt_tests {

using rlg::test::FakeRealtimeOs;

bool wrote_run(const FakeFrontEnd& fe) {
  for (const auto& t : fe.log) {
    if (t.op == rlg::hal::wire::kOpWrite && t.addr == rlg::hal::wire::kRegCtrl && (t.value & rlg::hal::wire::kCtrlRun)) return true;
  }
  return false;
}

TEST(Gyrod, RefusedRealtimeSettingExitsFiveBeforeSamplingWithNothingApplied) {
  const rlg::sim::Scenario s = paper(0.3);
  GyrodConfig cfg = base_config();
  cfg.sched_policy = rlg::hal::lnx::SchedPolicy::Fifo;
  cfg.sched_priority = 70;
  cfg.lock_memory = true;
  cfg.cpu = 1;
  FakeRealtimeOs os;
  os.lock_error = ENOMEM;  // RLIMIT_MEMLOCK too small, no CAP_IPC_LOCK
  Rig rig(s);
  rig.rt_os = &os;
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitRealtime);
  EXPECT_TRUE(run.log_has("3 real-time settings refused: realtime.lock_memory: mlockall(MCL_CURRENT | MCL_FUTURE) refused"));
  EXPECT_TRUE(run.log_has("RLIMIT_MEMLOCK is 8.0 MiB"));
  EXPECT_TRUE(run.log_has("undone: scheduling back to SCHED_OTHER, CPU affinity back to 0-1"));
  EXPECT_EQ(os.policy, SCHED_OTHER);
  EXPECT_EQ(os.cpus, (std::vector<int>{0, 1}));
  EXPECT_FALSE(os.locked);
  EXPECT_FALSE(wrote_run(rig.fe)) << "sampling never started";
  EXPECT_TRUE(rig.fe.log.empty()) << "the front end was not touched";
  EXPECT_TRUE(run.sent.empty());
  EXPECT_FALSE(rig.drdy.is_open()) << "devices closed again";
}

TEST(Gyrod, RealtimeSettingsHoldWhileSamplingAndAreUndoneAtTheEnd) {
  const rlg::sim::Scenario s = paper(0.3);
  GyrodConfig cfg = base_config();
  cfg.sched_policy = rlg::hal::lnx::SchedPolicy::Fifo;
  cfg.sched_priority = 70;
  cfg.lock_memory = true;
  cfg.cpu = 0;
  FakeRealtimeOs os;
  Rig rig(s);
  rig.rt_os = &os;
  int policy_while_sampling = -1;
  bool locked_while_sampling = false;
  rig.on_block = [&](Rig&) {
    policy_while_sampling = os.policy;
    locked_while_sampling = os.locked;
  };
  const Outcome run = rig.run(cfg);
  EXPECT_EQ(run.rc, kExitOk);
  EXPECT_EQ(policy_while_sampling, SCHED_FIFO);
  EXPECT_TRUE(locked_while_sampling);
  EXPECT_TRUE(run.log_has("5 sample thread: SCHED_FIFO priority 70, memory locked")) << "notice with what is in force";
  EXPECT_EQ(os.policy, SCHED_OTHER) << "undone after the loop";
  EXPECT_FALSE(os.locked);
}

TEST(Gyrod, FifoDepthBelowTheMinimumOfTheModeIsWarned) {
  const rlg::sim::Scenario s = paper(0.2);
  const auto need_other = rlg::hal::lnx::min_fifo_blocks(rlg::hal::lnx::kFifoBridgeOther, 2'000'000, 512);
  const auto need_fifo = rlg::hal::lnx::min_fifo_blocks(rlg::hal::lnx::kFifoBridgeFifo, 2'000'000, 512);
  ASSERT_GT(need_other, need_fifo) << "real-time scheduling needs the smaller FIFO";
  {
    Rig rig(s);
    rig.fe.fifo_blocks = need_other;  // enough for default scheduling: no warning
    const Outcome run = rig.run(base_config());
    EXPECT_EQ(run.rc, kExitOk);
    EXPECT_FALSE(run.log_has("below the"));
    EXPECT_TRUE(run.log_has(fmt::format("front end FIFO: {} blocks of 512 pairs", need_other)));
  }
  {
    Rig rig(s);
    rig.fe.fifo_blocks = need_other - 1;
    const Outcome run = rig.run(base_config());
    EXPECT_EQ(run.rc, kExitOk) << "a warning, not a refusal";
    EXPECT_TRUE(run.log_has(fmt::format("4 the front end's FIFO holds {} blocks of 512 pairs", need_other - 1)));
    EXPECT_TRUE(run.log_has(fmt::format("below the {} blocks", need_other)));
    EXPECT_TRUE(run.log_has("default scheduling needs"));
  }
  {
    // The same FIFO is enough with SCHED_FIFO and locked memory.
    Rig rig(s);
    FakeRealtimeOs os;
    rig.rt_os = &os;
    rig.fe.fifo_blocks = need_fifo;
    GyrodConfig cfg = base_config();
    cfg.sched_policy = rlg::hal::lnx::SchedPolicy::Fifo;
    cfg.sched_priority = 50;
    cfg.lock_memory = true;
    const Outcome run = rig.run(cfg);
    EXPECT_FALSE(run.log_has("below the"));
  }
  {
    Rig rig(s);
    FakeRealtimeOs os;
    rig.rt_os = &os;
    rig.fe.fifo_blocks = need_fifo - 1;
    GyrodConfig cfg = base_config();
    cfg.sched_policy = rlg::hal::lnx::SchedPolicy::Fifo;
    cfg.sched_priority = 50;
    cfg.lock_memory = true;
    const Outcome run = rig.run(cfg);
    EXPECT_TRUE(run.log_has(fmt::format("below the {} blocks", need_fifo))) << "SCHED_FIFO's minimum";
    EXPECT_TRUE(run.log_has("SCHED_FIFO with memory locked needs"));
  }
  {
    // A front end without the register: said once, no warning.
    Rig rig(s);
    rig.fe.fifo_depth_register = 0;
    const Outcome run = rig.run(base_config());
    EXPECT_EQ(run.rc, kExitOk);
    EXPECT_TRUE(run.log_has("5 the front end does not report its FIFO depth (FIFO_DEPTH reads 0)"));
  }
}

TEST(Gyrod, MinFifoBlocksIsOneBlockPlusTheBridgedTimeRoundedUp) {
  using rlg::hal::lnx::min_fifo_blocks;
  EXPECT_EQ(min_fifo_blocks(std::chrono::microseconds(256), 2'000'000, 512), 2U);
  EXPECT_EQ(min_fifo_blocks(std::chrono::microseconds(257), 2'000'000, 512), 3U);
  EXPECT_EQ(min_fifo_blocks(std::chrono::microseconds(0), 2'000'000, 512), 1U);
  EXPECT_EQ(min_fifo_blocks(std::chrono::microseconds(10'000), 1'000'000, 100), 101U);
}

}  // namespace rt_tests
