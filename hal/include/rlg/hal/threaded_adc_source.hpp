// Two cores for any run loop: ThreadedAdcSource<S> runs S::read() in a
// producer thread into a bounded queue of blocks, and its own read() (the
// consumer's, in the caller's thread) takes the reads from that queue. The
// consumer sees the same AdcRead results, in order, as it would reading S
// directly with spans of `read_pairs` pairs (a smaller span splits a read);
// the source's end and its exceptions arrive after the reads before them.
// Nobody spins: both sides wait on condition variables. The producer runs
// at most `depth` blocks of `reads_per_block` reads ahead of the consumer.
//
// For a source that produces in real time (a live ADC), a read reaches the
// consumer when its block is full: keep reads_per_block small there.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <deque>
#include <exception>
#include <mutex>
#include <span>
#include <thread>

#ifdef __linux__
#include <pthread.h>
#endif
#include <vector>

#include "rlg/hal/adc_source.hpp"

namespace rlg::hal {

struct ThreadedAdcOptions {
  std::uint32_t read_pairs = 1024;      ///< pairs per read of the source (the firmware's kMaxBlockSamples)
  std::uint32_t reads_per_block = 64;   ///< reads handed over together (one wake-up per block)
  std::uint32_t depth = 4;              ///< blocks in the queue: how far the producer runs ahead
};

template <AdcSource Source>
class ThreadedAdcSource {
 public:
  explicit ThreadedAdcSource(Source& src, ThreadedAdcOptions opt = {})
      : src_(src),
        opt_(sanitize(opt)),
        sample_rate_hz_(static_cast<double>(src.sample_rate_hz())),
        bits_(static_cast<int>(src.bits())),
        total_pairs_(static_cast<std::int64_t>(src.total_pairs())),
        blocks_(opt_.depth) {
    for (auto& b : blocks_) {
      b.data.resize(2 * static_cast<std::size_t>(opt_.read_pairs) * opt_.reads_per_block);
      b.reads.reserve(opt_.reads_per_block);
      free_.push_back(&b);
    }
    producer_ = std::thread([this] {
#ifdef __linux__
      pthread_setname_np(pthread_self(), "adc-producer");  // seen by top -H and tests/bench/thread_split.py
#endif
      produce();
    });
  }
  ~ThreadedAdcSource() {
    {
      std::lock_guard lock(m_);
      stop_ = true;
    }
    cv_free_.notify_all();
    producer_.join();  // the producer stops after the read it is in
  }
  ThreadedAdcSource(const ThreadedAdcSource&) = delete;
  ThreadedAdcSource& operator=(const ThreadedAdcSource&) = delete;

  AdcRead read(std::span<std::int16_t> interleaved) {
    for (;;) {
      if (cur_ && next_read_ < cur_->reads.size()) break;
      if (cur_ && cur_->error) {
        std::exception_ptr e = cur_->error;
        cur_->error = nullptr;
        finished_ = true;
        release_current();
        std::rethrow_exception(e);
      }
      if (cur_ && cur_->last) {
        finished_ = true;
        release_current();
      }
      if (finished_) return AdcRead{0, next_first_, true};
      release_current();
      std::unique_lock lock(m_);
      cv_full_.wait(lock, [this] { return !full_.empty(); });
      cur_ = full_.front();
      full_.pop_front();
      next_read_ = 0;
      offset_in_read_ = 0;
    }
    const AdcRead& r = cur_->reads[next_read_];
    const std::uint32_t left = r.pairs - offset_in_read_;
    const auto room = static_cast<std::uint32_t>(std::min<std::size_t>(interleaved.size() / 2, left));
    const std::size_t at = cur_->starts[next_read_] + 2 * static_cast<std::size_t>(offset_in_read_);
    if (room > 0) std::memcpy(interleaved.data(), cur_->data.data() + at, 4 * static_cast<std::size_t>(room));
    AdcRead out{room, r.first_sample + offset_in_read_, false};
    offset_in_read_ += room;
    if (offset_in_read_ >= r.pairs && (room > 0 || r.pairs == 0)) {
      out.end = r.end;
      ++next_read_;
      offset_in_read_ = 0;
    }
    next_first_ = out.first_sample + out.pairs;
    if (out.end) finished_ = true;
    return out;
  }
  double sample_rate_hz() const { return sample_rate_hz_; }
  int bits() const { return bits_; }
  std::int64_t total_pairs() const { return total_pairs_; }

 private:
  struct Block {
    std::vector<std::int16_t> data;
    std::vector<AdcRead> reads;
    std::vector<std::size_t> starts;  ///< where each read's samples begin in data
    std::exception_ptr error;         ///< the source threw after these reads
    bool last = false;                ///< the source ended (or threw) in this block
  };

  static ThreadedAdcOptions sanitize(ThreadedAdcOptions o) {
    if (o.read_pairs == 0) o.read_pairs = 1;
    if (o.reads_per_block == 0) o.reads_per_block = 1;
    if (o.depth < 2) o.depth = 2;
    return o;
  }

  void release_current() {
    if (!cur_) return;
    {
      std::lock_guard lock(m_);
      free_.push_back(cur_);
    }
    cur_ = nullptr;
    cv_free_.notify_one();
  }

  void produce() {
    for (;;) {
      Block* b = nullptr;
      {
        std::unique_lock lock(m_);
        cv_free_.wait(lock, [this] { return stop_.load() || !free_.empty(); });
        if (stop_.load()) return;
        b = free_.front();
        free_.pop_front();
      }
      b->reads.clear();
      b->starts.clear();
      b->error = nullptr;
      b->last = false;
      std::size_t at = 0;
      const std::size_t span_len = 2 * static_cast<std::size_t>(opt_.read_pairs);
      while (b->reads.size() < opt_.reads_per_block) {
        try {
          const AdcRead r = src_.read(std::span<std::int16_t>(b->data.data() + at, span_len));
          b->reads.push_back(r);
          b->starts.push_back(at);
          at += 2 * static_cast<std::size_t>(r.pairs);
          if (r.end) b->last = true;
        } catch (...) {
          b->error = std::current_exception();
          b->last = true;
        }
        if (b->last || stop_.load(std::memory_order_relaxed)) break;
      }
      {
        std::lock_guard lock(m_);
        full_.push_back(b);
      }
      cv_full_.notify_one();
      if (b->last) return;
    }
  }

  Source& src_;
  const ThreadedAdcOptions opt_;
  const double sample_rate_hz_;
  const int bits_;
  const std::int64_t total_pairs_;
  std::vector<Block> blocks_;

  std::mutex m_;
  std::condition_variable cv_free_, cv_full_;
  std::deque<Block*> free_, full_;
  std::atomic<bool> stop_{false};  ///< set under m_ (the waits see it), read between reads without it

  // The consumer's side (its thread only).
  Block* cur_ = nullptr;
  std::size_t next_read_ = 0;
  std::uint32_t offset_in_read_ = 0;
  std::uint64_t next_first_ = 0;
  bool finished_ = false;
  std::thread producer_;
};

}  // namespace rlg::hal
