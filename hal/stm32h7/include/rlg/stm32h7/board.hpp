// The NUCLEO-H743ZI2 (MB1364) as this port wires it. Pins are on the ST Zio
// connectors (UM2407): the Arduino-compatible SPI_A group for the ADC
// front end, D8 for its data-ready line, and FDCAN1 on CN9 for an external
// CAN transceiver (the Nucleo has none).
//
//   signal            pin   Zio   AF   peripheral
//   SCLK              PA5   D13   5    SPI1_SCK
//   MISO              PA6   D12   5    SPI1_MISO
//   MOSI              PB5   D11   5    SPI1_MOSI
//   CS#               PD14  D10   -    GPIO output (software chip select)
//   DRDY              PF3   D8    -    GPIO input, EXTI3 rising edge
//   CAN RX            PD0   D67   9    FDCAN1_RX (CN9)
//   CAN TX            PD1   D66   9    FDCAN1_TX (CN9)
//   LD1 green         PB0   -     -    heartbeat (toggles every 1000 blocks)
//   LD3 red           PB14  -     -    fault (start-up failure)
#pragma once

#include <cstdint>

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/pipeline_config.hpp"
#include "rlg/hal/adc_wire.hpp"
#include "rlg/stm32h7/gpio.hpp"
#include "rlg/stm32h7/regs.hpp"

namespace rlg::stm32h7::board {

inline constexpr PinConfig kSck{kPortA, 5, PinMode::Alternate, 5, PinSpeed::VeryHigh};
inline constexpr PinConfig kMiso{kPortA, 6, PinMode::Alternate, 5, PinSpeed::VeryHigh};
inline constexpr PinConfig kMosi{kPortB, 5, PinMode::Alternate, 5, PinSpeed::VeryHigh};
inline constexpr PinConfig kCs{kPortD, 14, PinMode::Output, 0, PinSpeed::VeryHigh, PinPull::None, false, true};
/// Pull-down: an unconnected front end reads as "no data", never as a stuck-high DRDY.
inline constexpr PinConfig kDrdy{kPortF, 3, PinMode::Input, 0, PinSpeed::Low, PinPull::Down};
inline constexpr PinConfig kCanRx{kPortD, 0, PinMode::Alternate, 9, PinSpeed::High};
inline constexpr PinConfig kCanTx{kPortD, 1, PinMode::Alternate, 9, PinSpeed::High};
inline constexpr PinConfig kLedGreen{kPortB, 0, PinMode::Output};
inline constexpr PinConfig kLedRed{kPortB, 14, PinMode::Output};

inline constexpr PinConfig kAllPins[] = {kSck, kMiso, kMosi, kCs, kDrdy, kCanRx, kCanTx, kLedGreen, kLedRed};

inline constexpr unsigned kDrdyExtiLine = 3;      ///< EXTI line = pin number; IRQ EXTI3 (9)
inline constexpr unsigned kRxStream = 0;          ///< DMA1 stream 0 <- DMAMUX1 channel 0 <- spi1_rx_dma
inline constexpr unsigned kTxStream = 1;          ///< DMA1 stream 1 <- DMAMUX1 channel 1 <- spi1_tx_dma
/// DRDY and RX-DMA interrupts share one priority: they never preempt each
/// other, and the main loop masks both with PRIMASK for its short sections.
inline constexpr std::uint8_t kIntakeIrqPriority = 0x40;

/// The front end the image expects (hal/adc-wire-protocol.md defaults).
inline constexpr std::uint16_t kWatermark = 512;                    ///< pairs per block: 256 us at 2 MSPS
inline constexpr std::uint32_t kFrameBytes = hal::wire::frame_bytes(kWatermark);  ///< 2066
inline constexpr std::uint32_t kTransferBytes = 1 + kFrameBytes;    ///< opcode byte + frame: 2067
static_assert(kWatermark <= fw::kMaxBlockSamples);

/// The pipeline's boot configuration: 2 MSPS, 14 bit, the paper's 359 Hz
/// dither, one record per second, classic CAN frames.
inline constexpr fw::PipelineConfig boot_config() {
  fw::PipelineConfig c{};
  c.sample_rate_hz = 2'000'000;
  c.adc_bits = 14;
  c.dither_frequency_millihz = 359'000;
  c.output_rate_millihz = 1'000;
  return c;
}
inline constexpr fw::can::FrameFormat kFrameFormat = fw::can::FrameFormat::Classic;

/// The longest the main loop keeps the intake waiting: one pass with the
/// worst block, the frame decode (bounded at 13,600 instructions by the test
/// stm32h7.m4_decode_instructions) and the pipeline's worst block (88,600
/// instructions for a 1024-pair block on the Cortex-M4 image, README
/// "Benchmarks": a bound for 512 pairs), at one instruction per cycle. Not
/// measured on an H7 (hal/stm32h7/README.md).
inline constexpr std::uint32_t kWorstBlockCycles = 13'600 + 88'600;
/// That pass at the slower clock plan (400 MHz: 255.5 us), with the wire
/// document's margin of 2, rounded up (511 us): the time the front end's
/// FIFO must bridge.
inline constexpr std::uint64_t kFifoBridgeUs = (2ULL * kWorstBlockCycles + 399) / 400;
/// The shallowest FIFO the image accepts (FIFO_DEPTH, blocks of kWatermark
/// pairs at 2 MSPS): 1 + ceil(511 us / 256 us) = 3.
inline constexpr std::uint32_t kMinFifoBlocks =
    hal::wire::min_fifo_blocks(kFifoBridgeUs, boot_config().sample_rate_hz, kWatermark);

/// Configure every pin of the port (port clocks must be on).
template <Register R>
void configure_pins(Periph<R>& p) {
  for (const PinConfig& c : kAllPins) configure_pin(*p.gpio[c.port], c);
}

}  // namespace rlg::stm32h7::board
