#include "daemon.hpp"

#include <cstring>
#include <memory>
#include <vector>

#include "fw_record.hpp"
#include "records.hpp"
#include "rlg/fw/can_node.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/hal/run_loop.hpp"

namespace rlg::gyrod {

namespace {

using Clock = hal::lnx::Clock;
using hal::lnx::AdcEvent;
using hal::lnx::LinkState;

/// The pipeline's own record sink (the CAN node is attached beside it): the
/// count, and the CSV when asked. Sinks run inside the firmware, which has no
/// exceptions: a failed write is kept and reported between blocks.
struct Output {
  std::unique_ptr<host::RecordsWriter> csv;
  double fs = 0;
  std::uint64_t records = 0;
  std::string csv_error;
};

void on_record(void* ctx, const fw::OutputRecord& r) {
  auto* o = static_cast<Output*>(ctx);
  ++o->records;
  if (!o->csv || !o->csv_error.empty()) return;
  try {
    o->csv->add(host::from_firmware(r, o->fs));
  } catch (const std::exception& e) {
    o->csv_error = e.what();
  }
}

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

std::string adc_counts(const hal::lnx::AdcCounters& a) {
  return fmt::format("{} blocks ({} lost, {} corrupt, {} out of range, {} spurious reads, {} gaps, {} SPI errors)", a.blocks,
                     a.lost_blocks, a.crc_errors, a.range_errors, a.spurious_reads, a.sample_gaps, a.spi_errors);
}

std::string can_counts(const hal::lnx::CanLink& link, const fw::can::TxQueue& q) {
  const auto& c = link.counters();
  return fmt::format("CAN {}: {} frames sent, {} records and {} other frames dropped, {} records queued (high water {} of {}), "
                     "{} ENOBUFS, {} outages",
                     link_state_text(link.state()), c.frames_sent, q.dropped_records, q.dropped_frames, q.record_count,
                     q.high_water, fw::can::TxQueue::kRecordCapacity, c.enobufs, c.netdown + c.busoff + c.gone);
}

/// The run of records the node's queue dropped, once it is closed (or at
/// the stop): which sequences never reach the bus.
void log_dropped_run(const fw::can::NodeState& node, Logger& log) {
  const std::uint32_t first = node.drop_first_sequence, last = node.drop_last_sequence;
  if (node.drop_open) {
    log.warning("CAN transmit queue full: records {}..{} ({}) dropped, the last ones before the stop", first, last,
                last - first + 1);
  } else {
    log.warning("CAN transmit queue full: records {}..{} ({}) dropped; record {} carries can_records_dropped ({} records "
                "dropped in all)",
                first, last, last - first + 1, last + 1, node.tx.dropped_records);
  }
}

}  // namespace

int run_daemon(const GyrodConfig& cfg, const fw::PipelineConfig& pipeline, Devices& dev, Logger& log,
               const std::atomic<bool>& stop, RunSummary* summary) {
  Clock& clock = dev.clock;
  std::string error;

  // ---- devices ----
  if (!dev.drdy.open(error)) {
    log.error("data-ready line: {}", error);
    return kExitDevice;
  }
  log.info("data-ready: {} line {} through {}", cfg.gpio_chip, cfg.gpio_line, dev.drdy.api());
  hal::lnx::CanLinkConfig lc;
  lc.ifname = cfg.can_interface;
  lc.fd = cfg.can_fd;
  hal::lnx::CanLink link(dev.can, lc, clock);
  if (!link.open(error)) {
    log.error("CAN: {}", error);
    dev.drdy.close();
    return kExitDevice;
  }
  hal::lnx::AdcConfig ac;
  ac.sample_rate_hz = cfg.sample_rate_hz;
  ac.bits = cfg.bits;
  ac.watermark = cfg.watermark;
  ac.max_message_bytes = cfg.max_message_bytes;
  hal::lnx::SpidevAdcSource src(dev.spi, dev.drdy, ac);

  // ---- firmware and node (about 100 KB of state, allocated once) ----
  auto st = std::make_unique<fw::PipelineState>();
  auto node = std::make_unique<fw::can::NodeState>();
  const fw::can::FrameFormat format = cfg.can_fd ? fw::can::FrameFormat::Fd : fw::can::FrameFormat::Classic;
  Output out;
  out.fs = cfg.sample_rate_hz;
  fw::Status status = fw::pipeline_init(*st, pipeline, fw::RecordSink{on_record, &out});
  if (status == fw::Status::Ok) status = fw::can::node_init(*node, *st, format);
  if (status != fw::Status::Ok) {
    log.error("firmware configuration refused: {}", fw::status_text(status));
    return kExitConfig;
  }
  if (!cfg.records.empty()) {
    host::RecordsMeta meta;
    meta.source = "rlg-gyrod";
    meta.input = fmt::format("{}, DRDY {} line {}, CAN {}", cfg.spi_device, cfg.gpio_chip, cfg.gpio_line, cfg.can_interface);
    meta.sample_rate_hz = cfg.sample_rate_hz;
    meta.adc_bits = cfg.bits;
    meta.dither_frequency_hz = cfg.dither_frequency_hz;
    meta.output_rate_hz = cfg.output_rate_hz;
    meta.sync = cfg.sync == fw::SyncMethod::Turnaround ? "turnaround" : "midway";
    meta.interpolation = cfg.interpolation;
    meta.calibration = cfg.calibration.empty() ? "none" : cfg.calibration;
    try {
      // A log that grows while the daemon runs (flushed at every statistics line).
      out.csv = std::make_unique<host::RecordsWriter>(cfg.records, meta, host::Placement::InPlace);
    } catch (const host::OutputError& e) {
      log.error("records file: {}", e.what());
      return kExitFailure;
    }
  }
  // ---- real time: before sampling starts, with the loop's memory allocated ----
  std::vector<std::int16_t> buf(2U * fw::kMaxBlockSamples);
  hal::lnx::RealtimeOs& rt_os = dev.realtime_os != nullptr ? *dev.realtime_os : hal::lnx::linux_realtime_os();
  const hal::lnx::MemoryRegion regions[] = {{st.get(), sizeof(fw::PipelineState)},
                                            {node.get(), sizeof(fw::can::NodeState)},
                                            {buf.data(), buf.size() * sizeof(std::int16_t)}};
  const hal::lnx::RealtimeResult rt = hal::lnx::apply_realtime(realtime_config(cfg), regions, rt_os);
  if (!rt.ok) {
    log.error("real-time settings refused: {}", rt.error);
    link.close();
    dev.drdy.close();
    return kExitRealtime;
  }
  log.notice("sample thread: {}", rt.summary);
  const auto revert = [&] {
    if (const std::string e = hal::lnx::revert_realtime(rt, rt_os); !e.empty()) log.warning("real-time settings: could not undo {}", e);
  };

  if (!src.start(error)) {
    log.error("ADC front end on {}: {}", cfg.spi_device, error);
    revert();
    link.close();
    dev.drdy.close();
    return kExitDevice;
  }
  // The FIFO the board has against what this scheduling needs
  // (hal/adc-wire-protocol.md, "FIFO depth").
  {
    const bool rt_mode = cfg.sched_policy == hal::lnx::SchedPolicy::Fifo && cfg.lock_memory;
    const auto bridge = rt_mode ? hal::lnx::kFifoBridgeFifo : hal::lnx::kFifoBridgeOther;
    const std::uint32_t need = hal::lnx::min_fifo_blocks(bridge, cfg.sample_rate_hz, cfg.watermark);
    const double block_ms = 1e3 * cfg.watermark / static_cast<double>(cfg.sample_rate_hz);
    const char* mode = rt_mode ? "SCHED_FIFO with memory locked" : "default scheduling";
    if (src.fifo_depth() == 0) {
      log.notice("the front end does not report its FIFO depth (FIFO_DEPTH reads 0); with {} it needs {} blocks of {} pairs "
                 "({:.1f} ms, hal/adc-wire-protocol.md)",
                 mode, need, cfg.watermark, need * block_ms);
    } else if (src.fifo_depth() < need) {
      log.warning("the front end's FIFO holds {} blocks of {} pairs ({:.1f} ms), below the {} blocks ({:.1f} ms) that {} needs "
                  "(hal/adc-wire-protocol.md, FIFO depth): expect lost blocks under load{}",
                  src.fifo_depth(), cfg.watermark, src.fifo_depth() * block_ms, need, need * block_ms, mode,
                  rt_mode ? "" : "; realtime.policy \"fifo\" with realtime.lock_memory needs fewer");
    } else {
      log.info("front end FIFO: {} blocks of {} pairs ({:.1f} ms); {} needs {}", src.fifo_depth(), cfg.watermark,
               src.fifo_depth() * block_ms, mode, need);
    }
  }
  log.notice("running: {} at {} Hz, {} bit, {} pairs a block; {} records/s as {} frames on {}", cfg.spi_device, cfg.sample_rate_hz,
             cfg.bits, cfg.watermark, cfg.output_rate_hz, cfg.can_fd ? "CAN FD" : "classic CAN", cfg.can_interface);

  // ---- the loop ----
  const auto t_start = clock.now();
  auto last_data = t_start, last_stats = t_start, last_lost_log = t_start, spi_fail_since = t_start;
  bool data_started = false, idle_warned = false, line_warned = false, spi_failing = false, stopped_warned = false;
  std::uint64_t lost_reported = 0, lost_logged = 0, bad_frames = 0, not_running_seen = 0;
  std::uint32_t drop_runs_logged = 0;
  LinkState last_state = link.state();
  int rc = kExitOk;
  const char* why = "SIGTERM/SIGINT";

  const hal::lnx::CanLink::FrameHandler handle = [&](const fw::can::Frame& f) {
    const std::uint64_t refused = node->commands_refused, accepted = node->commands_accepted;
    const std::uint32_t resets = node->resets;
    const fw::can::Refusal r = fw::can::node_on_frame(*node, f);
    if (node->commands_refused > refused) {
      log.notice("command frame 0x{:03X} refused: {}", f.id, fw::can::refusal_text(r));
    } else if (node->commands_accepted > accepted) {
      log.info("command 0x{:02X} from frame 0x{:03X} accepted", f.len > 0 ? f.data[0] : 0, f.id);
    }
    if (node->resets != resets) {
      log.notice("pipeline restarted by a RESET command: record sequence numbers start again at 0");
    }
  };

  // Between blocks: logs, lost blocks to the node, the CAN link (commands
  // in, frames out), statistics, and whether to go on.
  const auto between = [&](const hal::AdcRead& r) {
    const auto now = clock.now();
    if (r.pairs > 0) {
      if (dev.on_block) dev.on_block(r);
      if (!data_started) log.info("first block: sample {}", r.first_sample);
      if (idle_warned) log.notice("data flows again after {:.3f} s", seconds(last_data, now));
      data_started = true;
      last_data = now;
      idle_warned = line_warned = spi_failing = stopped_warned = false;
    } else {
      switch (src.last_event()) {
        case AdcEvent::Timeout:
          if (!idle_warned) {
            log.warning("no data-ready edge for {:.2f} ms (10 block periods): is the front end sampling? waiting",
                        1e-6 * static_cast<double>(src.wait_timeout().count()));
            idle_warned = true;
          }
          break;
        case AdcEvent::LineLost:
          if (!line_warned) log.warning("data-ready line lost ({}); re-opening with back-off", src.last_error());
          line_warned = true;
          break;
        case AdcEvent::SpiError:
          if (!spi_failing) {
            spi_failing = true;
            spi_fail_since = now;
            log.warning("ADC: {}", src.last_error());
          } else if (seconds(spi_fail_since, now) >= 2.0) {
            log.error("ADC: SPI messages failing for 2 s ({}): giving up", src.last_error());
            rc = kExitDeviceLost;
          }
          break;
        case AdcEvent::BadFrame:
          ++bad_frames;
          if (bad_frames <= 5 || bad_frames % 1000 == 0) log.warning("ADC: {} ({} so far)", src.last_error(), bad_frames);
          break;
        case AdcEvent::Empty:
          if (src.counters().not_running > not_running_seen && !stopped_warned) {
            log.notice("the front end reports NOT_RUNNING (sampling stopped)");
            stopped_warned = true;
          }
          break;
        case AdcEvent::Interrupted:
        case AdcEvent::Data: break;
      }
      if (rc != kExitOk) return false;
      if (cfg.exit_at_end && data_started &&
          (src.counters().not_running > not_running_seen || seconds(last_data, now) >= cfg.end_idle_s)) {
        why = "end of data";
        return false;
      }
      not_running_seen = src.counters().not_running;
    }
    // Lost ADC blocks go into the node status frame; the firmware flags
    // the record period (sample_gap) from the index jump itself.
    const std::uint64_t lost = src.counters().lost_blocks;
    if (lost > lost_reported) {
      fw::can::node_add_lost_blocks(*node, static_cast<std::uint32_t>(lost - lost_reported));
      lost_reported = lost;
      if (seconds(last_lost_log, now) >= 1.0 || lost_logged == 0) {
        log.warning("ADC: {} block(s) lost (FIFO overrun or discarded frame), {} in all; the records that span them carry sample_gap",
                    lost - lost_logged, lost);
        lost_logged = lost;
        last_lost_log = now;
      }
    }
    if (node->drop_runs > drop_runs_logged && !node->drop_open) {
      log_dropped_run(*node, log);
      drop_runs_logged = node->drop_runs;
    }
    link.pump(node->tx, handle);
    if (link.had_outage()) node->bus_recovered = true;
    if (link.state() != last_state) {
      if (link.state() == LinkState::Up) {
        log.notice("CAN {} is back up; {} records dropped so far", cfg.can_interface, node->tx.dropped_records);
      } else {
        log.warning("CAN {} {}: {}; records wait in the queue ({} records), then whole records are dropped, counted and "
                    "flagged",
                    cfg.can_interface, link_state_text(link.state()), link.last_error(), fw::can::TxQueue::kRecordCapacity);
      }
      last_state = link.state();
    }
    if (cfg.stats_interval_s > 0 && seconds(last_stats, now) >= cfg.stats_interval_s) {
      log.info("{:.0f} s: {}; {} records; {}", seconds(t_start, now), adc_counts(src.counters()), out.records, can_counts(link, node->tx));
      if (out.csv && out.csv_error.empty()) {
        try {
          out.csv->flush();
        } catch (const host::OutputError& e) {
          out.csv_error = e.what();
        }
      }
      last_stats = now;
    }
    if (cfg.exit_after_s > 0 && seconds(t_start, now) >= cfg.exit_after_s) {
      why = "--exit-after";
      return false;
    }
    return !stop.load(std::memory_order_relaxed);
  };
  if (!stop.load(std::memory_order_relaxed)) {
    const hal::RunEnd end = hal::run_blocks(src, *st, buf, between);
    if (end.status != fw::Status::Ok) {
      log.error("the firmware refused a block: {}", fw::status_text(end.status));
      rc = kExitFailure;
    }
  }

  // ---- shutdown: stop sampling, send what is queued (for a moment), close ----
  if (const int e = src.stop(); e != 0) log.warning("ADC: could not stop sampling: {}", std::strerror(e));
  revert();
  const bool flushed = link.flush(node->tx, clock.now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                              std::chrono::duration<double>(cfg.flush_timeout_s)));
  if (node->drop_runs > drop_runs_logged) log_dropped_run(*node, log);
  if (!flushed) {
    log.warning("CAN: {} queued frames ({} records) not sent within {} s", fw::can::tx_frames_waiting(node->tx),
                node->tx.record_count, cfg.flush_timeout_s);
  }
  log.notice("stopped ({}) after {:.1f} s: {}; {} records; {}", why, seconds(t_start, clock.now()), adc_counts(src.counters()),
             out.records, can_counts(link, node->tx));
  if (out.csv && out.csv_error.empty()) {
    try {
      out.csv->commit();
    } catch (const host::OutputError& e) {
      out.csv_error = e.what();
    }
  }
  if (!out.csv_error.empty()) {
    log.error("records file: {} (records after the failure are only on the bus)", out.csv_error);
    if (rc == kExitOk) rc = kExitFailure;
  }
  if (summary) {
    summary->adc = src.counters();
    summary->drdy = dev.drdy.counters();
    summary->can = link.counters();
    summary->records = out.records;
    summary->can_dropped_records = node->tx.dropped_records;
    summary->can_dropped_frames = node->tx.dropped_frames;
    summary->can_queued_at_exit = fw::can::tx_frames_waiting(node->tx);
    summary->commands_accepted = node->commands_accepted;
    summary->commands_refused = node->commands_refused;
    summary->flushed = flushed;
  }
  link.close();
  dev.drdy.close();
  return rc;
}

}  // namespace rlg::gyrod
