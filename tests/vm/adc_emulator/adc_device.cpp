#include "adc_device.hpp"

#include <algorithm>

namespace rlg::vm {

AdcDevice::AdcDevice(Config cfg, PairSource source, std::function<void(bool)> drdy, std::function<void()> on_finished)
    : cfg_(std::move(cfg)), source_(std::move(source)), drdy_cb_(std::move(drdy)), finished_cb_(std::move(on_finished)) {}

std::vector<std::uint8_t> AdcDevice::transaction(std::span<const std::uint8_t> mosi) {
  std::unique_lock lock(mu_);
  std::vector<std::uint8_t> miso(mosi.size(), 0x00);
  if (mosi.empty()) return miso;
  switch (static_cast<Opcode>(mosi[0])) {
    case Opcode::kWriteRegister:
      // A write shorter than 4 bytes never completes: nothing changes.
      if (mosi.size() >= 4) write_register(mosi[1], static_cast<std::uint16_t>((mosi[2] << 8) | mosi[3]));
      break;
    case Opcode::kReadRegister:
      if (mosi.size() >= 2) {
        ++stats_.register_reads;
        const std::uint16_t v = read_register_locked(mosi[1]);
        if (mosi.size() > 2) miso[2] = static_cast<std::uint8_t>(v >> 8);
        if (mosi.size() > 3) miso[3] = static_cast<std::uint8_t>(v);
      }
      break;
    case Opcode::kReadBlock: {
      // The block leaves the FIFO when the opcode is seen: a read that stops
      // early loses the rest of it, as a FIFO that shifts out would.
      const std::vector<std::uint8_t> frame = pop_frame();
      const std::size_t n = std::min(frame.size(), miso.size() - 1);
      std::copy_n(frame.begin(), n, miso.begin() + 1);
      if (n < frame.size() && frame.size() > frame_bytes(0)) ++stats_.short_block_reads;
      refill();
      break;
    }
    default:
      ++stats_.unknown_opcodes;
      break;
  }
  const bool finished_now = check_finished();
  lock.unlock();
  if (finished_now && finished_cb_) finished_cb_();
  return miso;
}

void AdcDevice::tick() {
  std::unique_lock lock(mu_);
  if (cfg_.fifo_blocks == 0 || !(ctrl_ & kCtrlRun)) return;
  close_block();
  update_drdy();
  const bool finished_now = check_finished();
  lock.unlock();
  if (finished_now && finished_cb_) finished_cb_();
}

AdcDeviceStats AdcDevice::stats() const {
  const std::lock_guard lock(mu_);
  return stats_;
}

bool AdcDevice::drdy() const {
  const std::lock_guard lock(mu_);
  return drdy_level_;
}

std::uint16_t AdcDevice::read_register(std::uint8_t addr) const {
  const std::lock_guard lock(mu_);
  return read_register_locked(addr);
}

std::uint16_t AdcDevice::read_register_locked(std::uint8_t addr) const {
  switch (static_cast<Register>(addr)) {
    case Register::kId: return kIdValue;
    case Register::kCtrl: return ctrl_;
    case Register::kWatermark: return watermark_;
    case Register::kBits: return static_cast<std::uint16_t>(cfg_.bits);
    case Register::kRateKhz: return cfg_.rate_khz;
    case Register::kOverruns: return overruns_;
    case Register::kFifoDepth: return static_cast<std::uint16_t>(std::min<std::uint32_t>(cfg_.fifo_blocks, 0xFFFF));
  }
  return 0x0000;  // unknown address
}

void AdcDevice::write_register(std::uint8_t addr, std::uint16_t value) {
  ++stats_.register_writes;
  switch (static_cast<Register>(addr)) {
    case Register::kCtrl:
      if (value & kCtrlFifoReset) {
        fifo_.clear();
        frame_counter_ = 0;
        sample_index_ = 0;
        pending_overrun_ = false;
        overruns_ = 0;
      }
      ctrl_ = value & kCtrlRun;  // FIFO_RESET clears itself
      refill();
      update_drdy();
      return;
    case Register::kWatermark:
      if (value >= kWatermarkMin && value <= kWatermarkMax) {
        watermark_ = value;
        return;
      }
      break;
    default:
      break;
  }
  ++stats_.bad_register_writes;
}

bool AdcDevice::out_of_blocks() {
  if (!stats_.source_exhausted && cfg_.max_blocks != 0 &&
      stats_.blocks_closed + stats_.blocks_dropped >= cfg_.max_blocks) {
    stats_.source_exhausted = true;
  }
  return stats_.source_exhausted;
}

bool AdcDevice::take_pairs() {
  scratch_.resize(2U * watermark_);
  const std::uint32_t got = source_(scratch_);
  stats_.pairs_consumed += got;
  if (got < watermark_) {
    stats_.source_exhausted = true;  // a partial block is never delivered
    return false;
  }
  return true;
}

void AdcDevice::note_overrun() {
  if (!pending_overrun_) {
    ++stats_.overrun_events;
    if (overruns_ < 0xFFFF) ++overruns_;
  }
  pending_overrun_ = true;
}

void AdcDevice::lose_blocks(std::uint32_t count) {
  for (std::uint32_t i = 0; i < count && !out_of_blocks(); ++i) {
    if (!take_pairs()) break;
    ++stats_.blocks_dropped;
    ++frame_counter_;
    sample_index_ += watermark_;
    note_overrun();
  }
}

void AdcDevice::close_block() {
  if (out_of_blocks()) return;
  if (const auto it = cfg_.drops.find(frame_counter_); it != cfg_.drops.end()) {
    const std::uint32_t k = it->second;
    cfg_.drops.erase(it);  // once: a FIFO_RESET does not replay it
    lose_blocks(k);
    if (out_of_blocks()) return;
  }
  if (!take_pairs()) return;
  if (cfg_.fifo_blocks != 0 && fifo_.size() >= cfg_.fifo_blocks) {
    // Overflow: the whole block is lost, the counters still count it.
    ++stats_.blocks_dropped;
    ++frame_counter_;
    sample_index_ += watermark_;
    note_overrun();
    return;
  }
  FrameHeader h;
  h.flags = pending_overrun_ ? kFlagOverrun : 0;
  h.frame_counter = frame_counter_;
  h.sample_index = static_cast<std::uint32_t>(sample_index_);
  const auto rail_lo = static_cast<std::int16_t>(-(1 << (cfg_.bits - 1)));
  const auto rail_hi = static_cast<std::int16_t>((1 << (cfg_.bits - 1)) - 1);
  if (std::any_of(scratch_.begin(), scratch_.end(), [&](std::int16_t c) { return c <= rail_lo || c >= rail_hi; })) {
    h.flags |= kFlagClip;
  }
  std::vector<std::uint8_t> frame = encode_frame(h, scratch_);
  if (cfg_.corrupt_crc.erase(frame_counter_) != 0) {
    frame.back() ^= 0xFF;
    ++stats_.crc_corrupted;
  }
  fifo_.push_back(std::move(frame));
  pending_overrun_ = false;
  ++stats_.blocks_closed;
  ++frame_counter_;
  sample_index_ += watermark_;
}

void AdcDevice::refill() {
  if (cfg_.fifo_blocks == 0 && (ctrl_ & kCtrlRun) && fifo_.empty()) close_block();
  update_drdy();
}

void AdcDevice::update_drdy() {
  const bool level = !fifo_.empty();
  if (level == drdy_level_) return;
  drdy_level_ = level;
  if (level) ++stats_.drdy_rises;
  if (drdy_cb_) drdy_cb_(level);
}

bool AdcDevice::check_finished() {
  if (stats_.finished || !stats_.source_exhausted || !fifo_.empty()) return false;
  stats_.finished = true;
  return true;
}

std::vector<std::uint8_t> AdcDevice::pop_frame() {
  if (!fifo_.empty()) {
    std::vector<std::uint8_t> f = std::move(fifo_.front());
    fifo_.pop_front();
    ++stats_.blocks_delivered;
    update_drdy();
    return f;
  }
  FrameHeader h;
  if (ctrl_ & kCtrlRun) {
    ++stats_.spurious_reads;
  } else {
    h.flags = kFlagNotRunning;
    ++stats_.not_running_reads;
  }
  h.frame_counter = frame_counter_;
  h.sample_index = static_cast<std::uint32_t>(sample_index_);
  return encode_frame(h, {});
}

}  // namespace rlg::vm
