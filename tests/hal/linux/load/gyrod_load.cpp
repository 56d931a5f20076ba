// rlg-gyrod-load: rlg-gyrod's whole block path at the real rate on this
// machine, with the machine kept busy (issue 15).
//
// The daemon's loop (run_daemon: data-ready wait, SPI block read, frame
// decode and block tracking, the firmware pipeline, the CAN node's queue and
// the CAN link) runs on its own thread against EmulatedFrontEnd: the wire
// protocol's front end closing 512-pair blocks every 256 us from
// CLOCK_MONOTONIC into a FIFO of --fifo-blocks, DRDY through an eventfd the
// daemon polls as it polls a GPIO line request. stress-ng (CPU, memory and
// I/O stressors on every core) is started before and stopped after each
// mode. Modes: default scheduling, and SCHED_FIFO + mlockall (the daemon's
// own realtime.* settings); the second is skipped, saying why, when the
// process may not have them.
//
// Checked per mode (exit 1 when one fails):
//   - read + lost = produced, block for block: every frame counter the front
//     end closed was either handed to the firmware (the daemon's reads, by
//     sample index) or lost in the FIFO, never both, never neither; the
//     daemon's lost_blocks equals the front end's losses it could see (those
//     before its last block);
//   - every lost block is flagged (sample_gap) on exactly the records that
//     span it: the periods that miss its samples and the one the stream
//     resumes in; no other record carries the flag;
//   - the records that went out on CAN equal, bit for bit, those of the
//     shared host run loop (rlg::hal::run_blocks, what rlg-run runs) over the
//     same samples: the blocks the daemon got, from the same sample buffer,
//     at their stream indices; so every lossless stretch is exact;
//   - nothing was corrupted, dropped on CAN or left unexplained.
// Printed: wake-up latency (DRDY rise to the start of the block read) p50,
// p99, p99.99, max; the age of every block at its read; lost blocks; the
// FIFO's high water; the emulator ticker's own lateness; the daemon
// thread's CPU share of one core. --json writes them with the histograms
// (for plot_load_latency.py).
//
// Exit codes: 0 passed, 1 a check failed, 2 bad options, 77 skipped (the
// ctest SKIP_RETURN_CODE): a mode that is not permitted, or stress-ng
// missing outside CI.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "daemon.hpp"
#include "emulated_front_end.hpp"
#include "output_file.hpp"
#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/simulator.hpp"

namespace {

using namespace rlg;
namespace can = rlg::fw::can;
using loadtest::BlockFate;
using loadtest::EmulatedDrdy;
using loadtest::EmulatedFrontEnd;
using loadtest::LatencyHistogram;

constexpr int kExitSkip = 77;

/// The CAN port of the test: every frame is taken (a bus with room), and the
/// records are reassembled from the frames as a receiver would.
class MemoryCanPort final : public hal::lnx::CanPort {
 public:
  std::vector<fw::OutputRecord> records;
  std::uint64_t frames = 0, status_frames = 0, bad_frames = 0;
  int open(const std::string&, const hal::lnx::CanPortOptions&, std::string&) override {
    open_ = true;
    return 0;
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  int send(const can::Frame& f) override {
    if (!open_) return EBADF;
    ++frames;
    if (f.id == can::kIdNodeStatus) {
      ++status_frames;
      return 0;
    }
    fw::OutputRecord r;
    const can::FeedResult res = can::feed(asm_, f, r);
    if (res == can::FeedResult::Complete) records.push_back(r);
    if (res == can::FeedResult::BadCrc || res == can::FeedResult::BadLength) ++bad_frames;
    return 0;
  }
  int receive(hal::lnx::CanRx&) override { return 0; }
  int wait(hal::lnx::CanWait what, std::chrono::milliseconds) override { return what == hal::lnx::CanWait::Writable ? 1 : 0; }
  std::uint64_t incomplete() const { return asm_.incomplete + asm_.crc_errors; }

 private:
  bool open_ = false;
  can::RecordAssembler asm_;
};

/// The blocks the daemon got, replayed from the same sample buffer: the
/// reference run's source.
class ReplaySource {
 public:
  ReplaySource(const std::vector<hal::AdcRead>& reads, std::span<const std::int16_t> loop) : reads_(reads), loop_(loop) {}
  hal::AdcRead read(std::span<std::int16_t> buf) {
    if (i_ >= reads_.size()) return {0, 0, true};
    hal::AdcRead r = reads_[i_++];
    const std::uint64_t L = loop_.size() / 2;
    for (std::uint32_t k = 0; k < r.pairs; ++k) {
      const std::uint64_t j = (r.first_sample + k) % L;
      buf[2 * k] = loop_[2 * j];
      buf[2 * k + 1] = loop_[2 * j + 1];
    }
    r.end = i_ == reads_.size();
    return r;
  }
  double sample_rate_hz() const { return 2e6; }
  int bits() const { return 14; }
  std::int64_t total_pairs() const { return -1; }

 private:
  const std::vector<hal::AdcRead>& reads_;
  std::span<const std::int16_t> loop_;
  std::size_t i_ = 0;
};
static_assert(hal::AdcSource<ReplaySource>);

/// stress-ng in its own process group, stopped (SIGTERM to the group, then
/// SIGKILL after 5 s) by stop() or the destructor, and sent SIGTERM by the
/// kernel should this program die first (PR_SET_PDEATHSIG); its --timeout
/// is a last backstop.
class Stressor {
 public:
  bool start(const std::vector<std::string>& args, std::string& error) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ < 0) {
      error = fmt::format("fork: {}", std::strerror(errno));
      return false;
    }
    if (pid_ == 0) {
      // Its own process group (stopped as one); SIGTERM when this program
      // dies (stress-ng then stops its workers), so a killed test leaves no load.
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(127);
      const int null = ::open("/dev/null", O_WRONLY);
      if (null >= 0) dup2(null, 1);
      execvp(argv[0], argv.data());
      _exit(127);
    }
    setpgid(pid_, pid_);  // also from here: no race with kill(-pid)
    // Early exit: a bad option, or no such program (127).
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      error = fmt::format("{} exited at once (status {})", args[0], WIFEXITED(st) ? WEXITSTATUS(st) : -1);
      pid_ = -1;
      return false;
    }
    return true;
  }
  /// Return: "" or what went wrong stopping it.
  std::string stop() {
    if (pid_ <= 0) return {};
    std::string note;
    if (kill(-pid_, SIGTERM) != 0) note = fmt::format("kill(-{}, SIGTERM): {}", pid_, std::strerror(errno));
    int st = 0;
    for (int i = 0; i < 50; ++i) {
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        return note;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    kill(-pid_, SIGKILL);
    waitpid(pid_, &st, 0);
    pid_ = -1;
    return note.empty() ? "stress-ng needed SIGKILL" : note;
  }
  ~Stressor() { (void)stop(); }
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

struct Options {
  double duration_s = 20;
  std::string modes = "both";
  std::uint32_t fifo_blocks = 4;
  bool stress = true;
  int stress_cpu = 0;  ///< 0: one per online CPU
  int stress_vm = 1, stress_io = 1, stress_hdd = 1;
  std::string vm_bytes = "256M";
  int priority = 50;
  int ticker_priority = 90;
  int cpu = -1;
  double loop_s = 2.0;
  double output_rate_hz = 100;
  std::string json_out;
  bool require_all = false;
  bool verbose = false;
};

struct ModeResult {
  std::string mode;
  bool ran = false;
  std::string skipped;
  int failures = 0;
  nlohmann::json j;
};

double us(std::int64_t ns) { return static_cast<double>(ns) / 1e3; }

/// The machine's CPU time from /proc/stat's "cpu" line: {all, steal} in ticks
/// (steal: time a hypervisor ran something else on our virtual CPUs).
std::pair<std::uint64_t, std::uint64_t> cpu_ticks() {
  std::FILE* f = std::fopen("/proc/stat", "r");
  if (f == nullptr) return {0, 0};
  unsigned long long v[8] = {};
  const int n = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]);
  std::fclose(f);
  if (n != 8) return {0, 0};
  std::uint64_t all = 0;
  for (const auto x : v) all += x;
  return {all, v[7]};
}

nlohmann::json hist_json(const LatencyHistogram& h) {
  nlohmann::json bins = nlohmann::json::array();
  for (const auto& [u, c] : h.nonzero()) bins.push_back({u, c});
  return {{"count", h.count()},
          {"p50_us", h.percentile_us(0.5)},
          {"p99_us", h.percentile_us(0.99)},
          {"p9999_us", h.percentile_us(0.9999)},
          {"max_us", us(h.max_ns())},
          {"bins_1us", bins}};
}

std::string hist_line(const LatencyHistogram& h) {
  return fmt::format("p50 {:.0f} us, p99 {:.0f} us, p99.99 {:.0f} us, max {:.0f} us ({} samples)", h.percentile_us(0.5),
                     h.percentile_us(0.99), h.percentile_us(0.9999), us(h.max_ns()), h.count());
}

/// Can this process have SCHED_FIFO + mlockall? Tried on a throwaway thread
/// and undone. Return: "" or the refusal.
std::string probe_realtime(int priority) {
  std::string why;
  std::thread t([&] {
    hal::lnx::RealtimeConfig c;
    c.policy = hal::lnx::SchedPolicy::Fifo;
    c.priority = priority;
    c.lock_memory = true;
    c.heap_reserve_bytes = 0;
    const auto r = hal::lnx::apply_realtime(c, {});
    if (!r.ok) {
      why = r.error;
      return;
    }
    if (const std::string e = hal::lnx::revert_realtime(r); !e.empty()) why = "could not undo the probe: " + e;
  });
  t.join();
  return why;
}

ModeResult run_mode(const std::string& mode, const Options& o, std::span<const std::int16_t> loop) {
  ModeResult res;
  res.mode = mode;
  const bool rt = mode == "fifo";
  if (rt) {
    if (const std::string why = probe_realtime(o.priority); !why.empty()) {
      res.skipped = "SCHED_FIFO + mlockall not permitted here: " + why;
      return res;
    }
  }
  res.ran = true;
  const std::uint32_t W = 512;
  const std::uint32_t fs = 2'000'000;
  const auto blocks = static_cast<std::uint64_t>(o.duration_s * fs / W);

  // ---- load ----
  Stressor stress;
  char tmpl[] = "/tmp/rlg-gyrod-load-XXXXXX";
  std::string tmpdir;
  if (o.stress) {
    if (mkdtemp(tmpl) == nullptr) {
      fmt::print(stderr, "mkdtemp: {}\n", std::strerror(errno));
      res.failures++;
      return res;
    }
    tmpdir = tmpl;
    const int ncpu = o.stress_cpu > 0 ? o.stress_cpu : static_cast<int>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));
    std::vector<std::string> args = {"stress-ng", "--cpu", std::to_string(ncpu), "--vm", std::to_string(o.stress_vm),
                                     "--vm-bytes", o.vm_bytes, "--io", std::to_string(o.stress_io), "--hdd",
                                     std::to_string(o.stress_hdd), "--hdd-bytes", "64M", "--temp-path", tmpdir,
                                     "--timeout", fmt::format("{}s", static_cast<int>(o.duration_s) + 120), "-q"};
    std::string error;
    if (!stress.start(args, error)) {
      fmt::print(stderr, "stress-ng could not be started: {}\n", error);
      std::filesystem::remove_all(tmpdir);
      res.failures++;
      return res;
    }
    std::string cmd;
    for (const auto& a : args) cmd += (cmd.empty() ? "" : " ") + a;
    fmt::print("[{}] load: {}\n", mode, cmd);
  }

  // ---- the front end and the daemon ----
  loadtest::EmulatorConfig ec;
  ec.fifo_blocks = o.fifo_blocks;
  ec.max_blocks = blocks;
  ec.ticker_priority = o.ticker_priority;
  EmulatedFrontEnd fe(ec, loop);
  hal::lnx::DataReadyConfig dc;
  hal::lnx::DataReady drdy(std::make_unique<EmulatedDrdy>(fe), dc);
  MemoryCanPort port;
  port.records.reserve(static_cast<std::size_t>(o.duration_s * o.output_rate_hz) + 100);
  gyrod::GyrodConfig cfg;
  cfg.spi_device = "emulated";
  cfg.gpio_chip = "emulated";
  cfg.can_interface = "memory";
  cfg.output_rate_hz = o.output_rate_hz;
  cfg.exit_at_end = true;
  cfg.end_idle_s = 0.5;
  cfg.stats_interval_s = 0;
  if (rt) {
    cfg.sched_policy = hal::lnx::SchedPolicy::Fifo;
    cfg.sched_priority = static_cast<std::uint32_t>(o.priority);
    cfg.lock_memory = true;
  }
  cfg.cpu = o.cpu;
  std::vector<hal::AdcRead> reads;
  reads.reserve(blocks + 16);
  std::int64_t cpu0 = -1, cpu1 = 0, wall0 = 0, wall1 = 0;
  std::uint64_t nblk = 0;
  auto thread_cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
  };
  gyrod::Devices dev{fe, drdy, port, hal::lnx::steady_clock(), nullptr, [&](const hal::AdcRead& r) {
                       reads.push_back(r);
                       if ((nblk++ & 255U) == 0) {
                         if (cpu0 < 0) {
                           cpu0 = thread_cpu();
                           wall0 = loadtest::monotonic_ns();
                         } else {
                           cpu1 = thread_cpu();
                           wall1 = loadtest::monotonic_ns();
                         }
                       }
                     }};
  std::vector<std::string> log_lines;
  gyrod::Logger log([&](gyrod::Priority p, const std::string& line) {
    log_lines.push_back(fmt::format("<{}>{}", static_cast<int>(p), line));
    if (o.verbose) fmt::print("[{}] daemon: <{}>{}\n", mode, static_cast<int>(p), line);
  });
  const std::string ticker_note = fe.start();
  if (!ticker_note.empty()) fmt::print("[{}] note: {}\n", mode, ticker_note);
  std::atomic<bool> stop{false};
  gyrod::RunSummary sum;
  int rc = -1;
  const fw::PipelineConfig pcfg = gyrod::pipeline_config(cfg);
  const auto ticks0 = cpu_ticks();
  std::thread daemon([&] { rc = gyrod::run_daemon(cfg, pcfg, dev, log, stop, &sum); });
  daemon.join();
  const auto ticks1 = cpu_ticks();
  const double steal = ticks1.first > ticks0.first ? static_cast<double>(ticks1.second - ticks0.second) /
                                                         static_cast<double>(ticks1.first - ticks0.first)
                                                   : 0;
  fe.stop();
  const std::string stress_note = stress.stop();
  if (!tmpdir.empty()) std::filesystem::remove_all(tmpdir);
  if (!stress_note.empty()) fmt::print("[{}] note: {}\n", mode, stress_note);

  // ---- checks ----
  int& fail = res.failures;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) {
      ++fail;
      fmt::print("[{}] FAILED: {}\n", mode, what);
    }
  };
  check(rc == gyrod::kExitOk, fmt::format("the daemon exited with {}", rc));
  for (const auto& l : log_lines) {
    if (l.rfind("<3>", 0) == 0 || (!o.verbose && (l.find("sample thread:") != std::string::npos || l.find("FIFO") != std::string::npos))) {
      fmt::print("[{}] daemon: {}\n", mode, l);
    }
  }
  const vm::AdcDeviceStats ds = fe.device_stats();
  const std::vector<BlockFate> fates = fe.fates();
  const std::uint64_t produced = ds.blocks_closed + ds.blocks_dropped;
  check(fates.size() == blocks && produced == blocks, fmt::format("the front end closed {} of {} blocks ({} ticks)", produced, blocks, fates.size()));
  check(ds.blocks_closed == ds.blocks_delivered, fmt::format("{} blocks left unread in the FIFO", ds.blocks_closed - ds.blocks_delivered));
  // The daemon's blocks, by frame counter (index / W).
  std::vector<std::uint8_t> got(blocks, 0);
  bool aligned = true;
  for (const auto& r : reads) {
    if (r.first_sample % W != 0 || r.pairs != W || r.first_sample / W >= blocks) {
      aligned = false;
      continue;
    }
    got[r.first_sample / W]++;
  }
  check(aligned, "a read that is not one whole block at its block's index");
  std::uint64_t delivered = 0, lost = 0, both = 0, neither = 0, twice = 0, last_delivered = 0;
  for (std::uint64_t k = 0; k < blocks && k < fates.size(); ++k) {
    const bool d = fates[k] == BlockFate::Delivered, l = fates[k] == BlockFate::Lost;
    delivered += d;
    lost += l;
    if (got[k] > 1) ++twice;
    if (got[k] && !d) ++both;
    if (!got[k] && d) ++neither;
    if (!d && !l) ++neither;
    if (d) last_delivered = k;
  }
  std::uint64_t trailing_lost = 0;
  for (std::uint64_t k = last_delivered + 1; k < fates.size(); ++k) trailing_lost += fates[k] == BlockFate::Lost;
  check(both == 0 && neither == 0 && twice == 0,
        fmt::format("block for block: {} read but not delivered, {} delivered but not read (or neither), {} read twice", both, neither, twice));
  check(delivered + lost == produced, fmt::format("read {} + lost {} != produced {}", delivered, lost, produced));
  check(sum.adc.blocks == delivered, fmt::format("the daemon counted {} blocks, the front end delivered {}", sum.adc.blocks, delivered));
  check(sum.adc.lost_blocks == lost - trailing_lost,
        fmt::format("the daemon counted {} lost blocks, the front end lost {} before its last block", sum.adc.lost_blocks, lost - trailing_lost));
  check(sum.adc.crc_errors + sum.adc.range_errors + sum.adc.spi_errors + sum.adc.index_mismatches == 0, "corrupt frames or SPI errors");
  check(ds.overrun_events == sum.adc.overrun_flags + (trailing_lost > 0 ? 1 : 0),
        fmt::format("OVERRUN flags seen {} != overrun episodes {}", sum.adc.overrun_flags, ds.overrun_events));
  check(fe.eventfd_write_failures() == 0, "DRDY eventfd writes failed");

  // Records: equal to the shared run loop on the same samples, by sequence
  // number. Whole records may be dropped from the CAN queue (a long gap's
  // records all come out in one block, more than its 256 frames): each is
  // counted by the node, and none may be part-sent.
  check(port.incomplete() == 0 && port.bad_frames == 0, "records incomplete or corrupt on CAN");
  std::vector<fw::OutputRecord> ref;
  {
    auto st = std::make_unique<fw::PipelineState>();
    const fw::Status s = fw::pipeline_init(*st, pcfg, fw::RecordSink{[](void* c, const fw::OutputRecord& r) {
                                             static_cast<std::vector<fw::OutputRecord>*>(c)->push_back(r);
                                           }, &ref});
    check(s == fw::Status::Ok, "the reference pipeline refused its configuration");
    ReplaySource src(reads, loop);
    std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
    check(hal::run_blocks(src, *st, buf).status == fw::Status::Ok, "the reference run refused a block");
  }
  const std::uint64_t dropped_records = sum.can_dropped_records;
  check(sum.can_dropped_frames == 0, fmt::format("{} CAN frames dropped besides whole records", sum.can_dropped_frames));
  check(port.records.size() + dropped_records == ref.size(),
        fmt::format("{} records on CAN + {} dropped whole != {} in the reference run", port.records.size(), dropped_records, ref.size()));
  std::uint64_t mismatched = 0;
  for (std::size_t i = 0; i < port.records.size(); ++i) {
    const auto& a = port.records[i];
    if (i > 0 && a.sequence <= port.records[i - 1].sequence) {
      if (mismatched++ < 3) fmt::print("[{}] record sequence {} after {}\n", mode, a.sequence, port.records[i - 1].sequence);
      continue;
    }
    if (a.sequence >= ref.size()) {
      ++mismatched;
      continue;
    }
    const auto& b = ref[a.sequence];
    if (a.end_sample != b.end_sample || a.x_q24 != b.x_q24 || a.y_q16 != b.y_q16 || a.z_q16 != b.z_q16 || a.g_q24 != b.g_q24 ||
        a.status != b.status || a.crossings != b.crossings) {
      if (mismatched++ < 3) fmt::print("[{}] record {} differs from the reference (end sample {} / {})\n", mode, a.sequence, a.end_sample, b.end_sample);
    }
  }
  check(mismatched == 0, fmt::format("{} records differ from the reference run", mismatched));

  // sample_gap on exactly the records that span a lost block: periods
  // [E - P, E) that meet [a, b] of a gap (a: its first missing sample, b: the
  // sample the stream resumes at). Losses before the first delivered block
  // are not gaps (the stream starts there), nor those after the last.
  const std::uint64_t P = static_cast<std::uint64_t>(fs / o.output_rate_hz);
  std::vector<std::pair<std::uint64_t, std::uint64_t>> gaps;
  {
    bool seen = false;
    std::uint64_t k = 0;
    while (k < fates.size()) {
      if (fates[k] == BlockFate::Delivered) {
        seen = true;
        ++k;
        continue;
      }
      std::uint64_t j = k;
      while (j < fates.size() && fates[j] != BlockFate::Delivered) ++j;
      if (seen && j < fates.size()) gaps.emplace_back(k * W, j * W);
      k = j;
    }
  }
  std::uint64_t flagged = 0, false_flags = 0, missed_flags = 0;
  std::size_t g = 0;
  for (const auto& r : ref) {
    const std::uint64_t E = r.end_sample, S = E >= P ? E - P : 0;
    while (g < gaps.size() && gaps[g].second < S) ++g;
    const bool spans = g < gaps.size() && gaps[g].first < E && gaps[g].second >= S;
    const bool has = (r.status & fw::status_bits::kSampleGap) != 0;
    flagged += has;
    if (has && !spans) {
      if (false_flags++ < 3) fmt::print("[{}] record {} (samples {}..{}) carries sample_gap but spans no lost block\n", mode, r.sequence, S, E);
    }
    if (!has && spans) {
      if (missed_flags++ < 3)
        fmt::print("[{}] record {} (samples {}..{}) spans lost samples {}..{} without sample_gap\n", mode, r.sequence, S, E, gaps[g].first,
                   gaps[g].second);
    }
  }
  check(false_flags == 0 && missed_flags == 0,
        fmt::format("sample_gap: {} records flagged without a lost block, {} spanning one unflagged", false_flags, missed_flags));
  check(ref.size() + 2 >= static_cast<std::size_t>(o.duration_s * o.output_rate_hz) * 9 / 10,
        fmt::format("only {} records", ref.size()));

  // ---- figures ----
  const double cpu_share = wall1 > wall0 && cpu0 >= 0 ? static_cast<double>(cpu1 - cpu0) / static_cast<double>(wall1 - wall0) : 0;
  fmt::print("[{}] {} blocks produced in {:.0f} s ({} pairs a block, one per {} us, FIFO {} blocks = {:.2f} ms): {} read, {} lost "
             "({} overrun episodes; {} after the last read), FIFO high water {} blocks\n",
             mode, produced, o.duration_s, W, 1'000'000ULL * W / fs, o.fifo_blocks, o.fifo_blocks * W * 1e3 / fs, delivered, lost,
             ds.overrun_events, trailing_lost, fe.fifo_high_water());
  fmt::print("[{}] wake-up latency (DRDY rise to block read): {}\n", mode, hist_line(fe.wakeup()));
  fmt::print("[{}] block age at read (close to read):        {}\n", mode, hist_line(fe.age()));
  fmt::print("[{}] emulator ticker lateness ({}):      {}\n", mode, fe.ticker_realtime() ? "SCHED_FIFO" : "not real-time", hist_line(fe.ticker_lateness()));
  fmt::print("[{}] steal time (the hypervisor ran other guests on our CPUs): {:.1f} % of the machine's CPU time\n", mode, 100 * steal);
  fmt::print("[{}] daemon thread CPU: {:.1f} % of one core; {} records ({} with sample_gap, {} gaps; {} dropped whole from the CAN queue), "
             "bit-exact with the shared run loop: {}\n",
             mode, 100 * cpu_share, ref.size(), flagged, gaps.size(), dropped_records, mismatched == 0 ? "yes" : "NO");
  fmt::print("[{}] {}\n", mode, fail == 0 ? "all checks passed" : fmt::format("{} check(s) FAILED", fail));
  res.j = {{"mode", mode},
           {"duration_s", o.duration_s},
           {"fifo_blocks", o.fifo_blocks},
           {"stress", o.stress},
           {"produced", produced},
           {"read", delivered},
           {"lost", lost},
           {"overrun_episodes", ds.overrun_events},
           {"fifo_high_water", fe.fifo_high_water()},
           {"records", ref.size()},
           {"records_dropped_on_can", dropped_records},
           {"records_flagged", flagged},
           {"cpu_share", cpu_share},
           {"steal_share", steal},
           {"ticker_realtime", fe.ticker_realtime()},
           {"wakeup", hist_json(fe.wakeup())},
           {"age", hist_json(fe.age())},
           {"ticker_lateness", hist_json(fe.ticker_lateness())},
           {"passed", fail == 0}};
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"rlg-gyrod-load: rlg-gyrod's block path at 2 MSPS against an in-process front-end emulator, under stress-ng load; "
               "checks every block and record, prints latency percentiles and lost blocks per scheduling mode"};
  app.add_option("-d,--duration", o.duration_s, "seconds of sampling per mode")->check(CLI::Range(1.0, 7200.0));
  app.add_option("-m,--modes", o.modes, "default, fifo (SCHED_FIFO + mlockall) or both")->check(CLI::IsMember({"default", "fifo", "both"}));
  app.add_option("--fifo-blocks", o.fifo_blocks, "the emulated front end's FIFO depth in 512-pair blocks")->check(CLI::Range(1, 65535));
  app.add_flag("!--no-stress", o.stress, "run without stress-ng (the CPU-share benchmark)");
  app.add_option("--stress-cpu", o.stress_cpu, "stress-ng --cpu workers (0: one per online CPU)");
  app.add_option("--stress-vm", o.stress_vm, "stress-ng --vm workers");
  app.add_option("--stress-vm-bytes", o.vm_bytes, "stress-ng --vm-bytes");
  app.add_option("--stress-io", o.stress_io, "stress-ng --io (sync) workers");
  app.add_option("--stress-hdd", o.stress_hdd, "stress-ng --hdd (write/read/unlink) workers");
  app.add_option("--priority", o.priority, "the daemon's SCHED_FIFO priority in the fifo mode")->check(CLI::Range(1, 98));
  app.add_option("--ticker-priority", o.ticker_priority, "the emulator ticker's SCHED_FIFO priority (0: none)")->check(CLI::Range(0, 99));
  app.add_option("--cpu", o.cpu, "pin the daemon's sample thread to this CPU (realtime.cpu)");
  app.add_option("--loop-s", o.loop_s, "seconds of the paper scenario in the sample buffer (looped)")->check(CLI::Range(0.5, 30.0));
  app.add_option("-r,--output-rate", o.output_rate_hz, "records per second")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--json", o.json_out, "write the figures and histograms here (for plot_load_latency.py)");
  app.add_flag("--require-all", o.require_all, "a mode that is not permitted fails (exit 1) instead of skipping");
  app.add_flag("-v,--verbose", o.verbose, "every daemon log line");
  CLI11_PARSE(app, argc, argv);

  if (o.stress) {
    const int e = std::system("command -v stress-ng >/dev/null 2>&1");
    if (e != 0) {
      if (std::getenv("CI") != nullptr) {
        fmt::print("stress-ng not found: install the Debian package stress-ng (the README's apt line)\n");
        return 1;
      }
      fmt::print("SKIPPED: stress-ng not found (Debian package stress-ng; the README's apt line installs it)\n");
      return kExitSkip;
    }
  }
  std::vector<std::int16_t> loop(2 * static_cast<std::size_t>(o.loop_s * 2e6));
  {
    std::filesystem::path base;
    nlohmann::json doc = sim::scenario_document("paper", &base);
    doc["duration_s"] = o.loop_s;
    sim::Simulator s(sim::parse_scenario(doc, base));
    s.generate(loop);
  }
  signal(SIGPIPE, SIG_IGN);
  std::vector<std::string> modes = o.modes == "both" ? std::vector<std::string>{"default", "fifo"} : std::vector<std::string>{o.modes};
  int failures = 0, ran = 0;
  std::vector<std::string> skipped;
  nlohmann::json out = {{"modes", nlohmann::json::array()}};
  for (const auto& m : modes) {
    ModeResult r = run_mode(m, o, loop);
    if (!r.ran) {
      fmt::print("[{}] SKIPPED: {}\n", m, r.skipped);
      skipped.push_back(m + ": " + r.skipped);
      continue;
    }
    ++ran;
    failures += r.failures;
    if (!r.j.is_null()) out["modes"].push_back(r.j);
  }
  if (!o.json_out.empty()) {
    try {
      rlg::host::OutputFile f(o.json_out);
      f.write(out.dump(1) + "\n");
      f.commit();
    } catch (const rlg::host::OutputError& e) {
      fmt::print(stderr, "{}\n", e.what());
      return 1;
    }
  }
  if (failures > 0) return 1;
  if (!skipped.empty() && (o.require_all || ran == 0)) {
    if (o.require_all) return 1;
    return kExitSkip;
  }
  return 0;
}
