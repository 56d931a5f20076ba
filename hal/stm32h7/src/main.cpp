// The NUCLEO-H743ZI2 image: clocks, pins, SPI1 + DMA intake of the ADC
// front end's blocks, the firmware pipeline, the CAN node on FDCAN1, the
// independent watchdog. No heap, no exceptions; every object is static.
//
// Main loop, one pass:
//   1. a finished DMA buffer? decode it, run the pipeline on it (records go
//      to the node's transmit queue), give the buffer back;
//   2. a block waiting with no transfer running? start it (missed edges);
//   3. CAN: bus-off recovery, received commands to the node (between blocks),
//      queued frames to the TX FIFO;
//   4. reload the watchdog if a block went through since the last reload.
#include <cstdint>

#include "rlg/fw/can_node.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/stm32h7/adc_source.hpp"
#include "rlg/stm32h7/block_processor.hpp"
#include "rlg/stm32h7/board.hpp"
#include "rlg/stm32h7/rcc.hpp"
#include "rlg/stm32h7/can_port.hpp"
#include "rlg/stm32h7/frontend.hpp"
#include "rlg/stm32h7/watchdog.hpp"

using namespace rlg::stm32h7;
namespace fw = rlg::fw;

namespace {

constexpr std::uint32_t kPolls = 1'000'000;  // bounded waits: ~ms at 480 MHz

// DTCM (.bss / .data): the pipeline (about 100 KB) and the decoded samples,
// touched for every sample pair.
fw::PipelineState g_pipeline;
std::int16_t g_samples[2 * board::kWatermark];
BlockIntake<HwReg, PrimaskLock> g_intake;
Fdcan<HwReg> g_can;
KickPolicy g_watchdog;
BlockProcessor g_block;
std::uint32_t g_reset_flags;  ///< RCC_RSR at boot (IWDG1RSTF: the watchdog reset the board); for a debugger

// AXI SRAM: whatever a DMA stream touches, and the node's 66 KB queue of records.
[[gnu::section(".axisram_data")]] fw::can::NodeState g_node;
[[gnu::section(".axisram_data"), gnu::aligned(32)]] std::uint8_t g_tx_pattern[board::kTransferBytes] = {
    rlg::hal::wire::kOpReadBlock};
[[gnu::section(".dma_buffers"), gnu::aligned(32)]] std::uint8_t g_rx[2][(board::kTransferBytes + 31) / 32 * 32];

void spin(std::uint32_t n) {
  for (std::uint32_t i = 0; i < n; ++i) asm volatile("" : : : "memory");  // not optimised away
}

/// Red LED on, green blinks `code` times, forever (before the watchdog runs).
[[noreturn]] void fatal(Periph<HwReg>& p, unsigned code) {
  GpioRegs<HwReg>& leds = *p.gpio[kPortB];
  pin_set(leds, board::kLedRed.pin);
  for (;;) {
    for (unsigned i = 0; i < code; ++i) {
      pin_set(leds, board::kLedGreen.pin);
      spin(4'000'000);
      pin_clear(leds, board::kLedGreen.pin);
      spin(4'000'000);
    }
    spin(20'000'000);
  }
}

}  // namespace

extern "C" void EXTI3_IRQHandler() { g_intake.on_drdy_irq(); }
extern "C" void DMA1_Stream0_IRQHandler() { g_intake.on_rx_dma_irq(); }

extern "C" [[noreturn]] void rlg_fault_handler() {
  hardware().gpio[kPortB]->BSRR.write(1U << board::kLedRed.pin);
  for (;;) {
  }
}

extern "C" [[noreturn]] void rlg_main() {
  Periph<HwReg> p = hardware();
  g_reset_flags = p.rcc->RSR.read();
  p.rcc->RSR.write(rcc::kRsrRmvf);

  enable_peripheral_clocks(*p.rcc);  // GPIO first, so a clock failure can still light the LED
  board::configure_pins(p);
  const ClockPlan& plan = plan_for(silicon_revision(*p.dbgmcu));
  if (clock_init(*p.rcc, *p.pwr, *p.flash, *p.syscfg, plan, kPolls) != ClockStatus::Ok) fatal(p, 1);

  spi_init(*p.spi1);
  FdcanConfig can_cfg;
  can_cfg.fd = board::kFrameFormat == fw::can::FrameFormat::Fd;
  g_can.attach(p.fdcan1, p.fdcan_ccu, p.can_ram);
  // A CAN failure is not fatal: the gyro runs, and check_bus() retries.
  (void)g_can.init(can_cfg, kPolls);

  // The pipeline's only record sink is the CAN node.
  if (fw::pipeline_init(g_pipeline, board::boot_config(), fw::RecordSink{}) != fw::Status::Ok ||
      fw::can::node_init(g_node, g_pipeline, board::kFrameFormat) != fw::Status::Ok) {
    fatal(p, 2);
  }
  g_block.samples = g_samples;
  g_block.max_pairs = board::kWatermark;

  // Front end: retried until it answers as configured (no watchdog yet).
  FrontEnd<HwReg> fe(*p.spi1, *p.gpio[kPortD], {board::kCs.pin}, kPolls);
  const fw::PipelineConfig boot = board::boot_config();
  const FrontEndConfig fe_cfg{board::kWatermark, boot.adc_bits, static_cast<std::uint16_t>(boot.sample_rate_hz / 1000),
                              board::kMinFifoBlocks};
  for (unsigned attempt = 0;; ++attempt) {
    FrontEndInfo info;
    if (fe.start(fe_cfg, info) == FrontEndStatus::Ok) break;
    pin_set(*p.gpio[kPortB], board::kLedRed.pin);
    spin(10'000'000);
    (void)attempt;
  }
  pin_clear(*p.gpio[kPortB], board::kLedRed.pin);

  g_intake.init({p.spi1, p.dma1, p.dmamux1, p.gpio[kPortD], p.gpio[kPortF], p.exti},
                {board::kRxStream, board::kTxStream, board::kCs.pin, board::kDrdy.pin}, g_rx[0], g_rx[1],
                g_tx_pattern, board::kTransferBytes);
  drdy_exti_init(*p.syscfg, *p.exti, kPortF, board::kDrdyExtiLine);
  nvic_enable(*p.nvic, irq::kExti3, board::kIntakeIrqPriority);
  nvic_enable(*p.nvic, irq::kDma1Stream0, board::kIntakeIrqPriority);
  (void)iwdg_start(*p.iwdg1, kWatchdogTimeout, kPolls);
  asm volatile("cpsie i" : : : "memory");

  std::uint32_t blocks = 0;
  for (;;) {
    const int b = g_intake.take();
    if (b >= 0) {
      (void)process_block(g_block, g_node, g_intake.frame(b), g_intake.frame_bytes(), g_watchdog);
      g_intake.release(b);
      if (++blocks % 1000 == 0) {
        GpioRegs<HwReg>& leds = *p.gpio[kPortB];
        if (pin_read(leds, board::kLedGreen.pin)) {
          pin_clear(leds, board::kLedGreen.pin);
        } else {
          pin_set(leds, board::kLedGreen.pin);
        }
      }
    }
    g_intake.service();
    (void)g_can.check_bus(g_node);
    (void)g_can.pump_rx(g_node);
    (void)g_can.pump_tx(g_node.tx);
    (void)iwdg_service(*p.iwdg1, g_watchdog);
  }
}
