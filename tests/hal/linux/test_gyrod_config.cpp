// rlg-gyrod's configuration: the shipped default file is valid and equals
// the built-in defaults, every kind of bad value is refused with its field
// (and the option it came from), the calibration file is read through the
// shared reader, and the bus-load figures come from the real frames.
#include <gtest/gtest.h>

#include <fstream>

#include "daemon_config.hpp"
#include "rlg/fw/can_protocol.hpp"

namespace {

using namespace rlg::gyrod;
using nlohmann::json;

std::string error_of(const json& doc, const Origins& origins = {}) {
  try {
    const GyrodConfig c = parse_config(doc, "/etc/rlg-gyrod", origins);
    (void)pipeline_config(c);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(GyrodConfig, ShippedDefaultFileIsValidAndRoundTrips) {
  const json doc = read_config_file(RLG_SOURCE_DIR "/host_tools/rlg-gyrod/packaging/rlg-gyrod.json");
  const GyrodConfig c = parse_config(doc, RLG_SOURCE_DIR "/packaging");
  EXPECT_EQ(c.spi_device, "/dev/spidev0.0");
  EXPECT_EQ(c.watermark, 512U);
  EXPECT_EQ(c.can_interface, "can0");
  EXPECT_FALSE(c.can_fd);
  EXPECT_EQ(c.output_rate_hz, 100.0);
  // Every field it has is one parse_config reads, and to_json writes them all back.
  EXPECT_EQ(to_json(parse_config(to_json(c))), to_json(c));
  const rlg::fw::PipelineConfig p = pipeline_config(c);
  EXPECT_EQ(p.output_rate_millihz, 100'000U);
  EXPECT_EQ(p.dither_frequency_millihz, 359'000U);
  EXPECT_FALSE(p.compensation.enabled);
  // The shipped file says what the built-in defaults are, and the empty
  // document is those defaults.
  EXPECT_EQ(to_json(c).dump(), to_json(GyrodConfig{}).dump());
  EXPECT_EQ(to_json(parse_config(json::object())).dump(), to_json(GyrodConfig{}).dump());
}

TEST(GyrodConfig, BadValuesNameTheirField) {
  EXPECT_EQ(error_of({{"adc", {{"spi_speed_hz", "fast"}}}}), "adc.spi_speed_hz: expected an integer in [1000, 200000000] Hz, got string");
  EXPECT_EQ(error_of({{"adc", {{"bits", 20}}}}), "adc.bits: 20 is out of range [8, 16]");
  EXPECT_EQ(error_of({{"adc", {{"sample_rate_hz", 2000500}}}}),
            "adc.sample_rate_hz: 2000500 Hz is not a whole number of kHz (the front end's RATE_KHZ register)");
  EXPECT_EQ(error_of({{"adc", {{"spi_device", ""}}}}), "adc.spi_device: must not be empty");
  EXPECT_EQ(error_of({{"can", {{"frames", "xl"}}}}), "can.frames: \"xl\" is not one of \"classic\", \"fd\"");
  EXPECT_EQ(error_of({{"can", {{"interface", 0}}}}), "can.interface: expected a string, got integer");
  EXPECT_EQ(error_of({{"pipeline", {{"interpolation", 1}}}}), "pipeline.interpolation: expected true or false, got integer");
  EXPECT_EQ(error_of({{"pipeline", {{"output_rate_hz", 5000}}}}), "pipeline.output_rate_hz: 5000 records/s is out of range [0.001, 1000]");
  EXPECT_EQ(error_of({{"pipeline", {{"estimate", {{"records", 3}, {"slices", 8}}}}}}),
            "pipeline.estimate.records: 3 records in 8 slices leaves fewer than 2 records per slice");
  EXPECT_EQ(error_of({{"data_ready", {{"line", -1}}}}), "data_ready.line: -1 is out of range [0, 65535]");
  EXPECT_EQ(error_of({{"run", {{"end_idle_s", 0}}}}), "run.end_idle_s: 0 s is out of range [0.01, 3600]");
  EXPECT_EQ(error_of(json::array()), "configuration: expected an object, got array");
  EXPECT_EQ(error_of({{"adc", 5}}), "adc: expected an object, got integer");
}

TEST(GyrodConfig, UnknownFieldsAreRefusedWithTheAllowedOnes) {
  const std::string e = error_of({{"can", {{"interfce", "can0"}}}});
  EXPECT_EQ(e.rfind("can.interfce: unknown field (allowed here: ", 0), 0U) << e;
  EXPECT_NE(e.find("interface"), std::string::npos) << e;
  EXPECT_EQ(error_of({{"spi", {}}}).rfind("spi: unknown field", 0), 0U);
}

TEST(GyrodConfig, WatermarkMustFitTheSpiMessage) {
  EXPECT_EQ(error_of({{"adc", {{"watermark", 1019}}}}), "(accepted)");
  const std::string e = error_of({{"adc", {{"watermark", 1020}}}});
  EXPECT_NE(e.find("adc.watermark: 1020 pairs make 4099-byte SPI messages"), std::string::npos) << e;
  EXPECT_NE(e.find("at most 1019 pairs"), std::string::npos) << e;
  EXPECT_EQ(error_of({{"adc", {{"watermark", 2000}, {"max_message_bytes", 16384}}}}), "(accepted)");
}

TEST(GyrodConfig, ErrorsSayWhichOptionTheValueCameFrom) {
  json doc = json::object();
  set_path(doc, "pipeline.output_rate_hz", 7);
  const std::string e = error_of(doc, {{"pipeline.output_rate_hz", "--output-rate"}});
  // 7 records/s is in range; the firmware refuses it (2 MHz / 7 is not whole).
  EXPECT_NE(e.find("pipeline: the firmware refuses this configuration: output rate: 7 records/s gives an output period of "
                   "285714 samples at 2000000 Hz; it must be a whole number of samples"),
            std::string::npos) << e;
  json doc2 = json::object();
  set_path(doc2, "adc.bits", 3);
  EXPECT_EQ(error_of(doc2, {{"adc.bits", "--bits"}}), "adc.bits (from --bits): 3 is out of range [8, 16]");
}

TEST(GyrodConfig, SetPathBuildsObjectsAndOverrides) {
  json doc = {{"can", {{"interface", "can0"}, {"bitrate", 500000}}}};
  set_path(doc, "can.interface", "vcan0");
  set_path(doc, "pipeline.estimate.records", 600);
  EXPECT_EQ(doc["can"]["interface"], "vcan0");
  EXPECT_EQ(doc["can"]["bitrate"], 500000);
  EXPECT_EQ(doc["pipeline"]["estimate"]["records"], 600);
}

TEST(GyrodConfig, CalibrationFileIsReadRelativeToTheConfigFile) {
  const std::string dir = ::testing::TempDir() + "gyrod_cal";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/calibration.json") << R"({"a": 1e-4, "b": -2e-4, "a_q40": 109951163, "b_q40": -219902326})";
  const GyrodConfig c = parse_config({{"pipeline", {{"calibration", "calibration.json"}}}}, dir);
  EXPECT_EQ(c.calibration, dir + "/calibration.json");
  const rlg::fw::PipelineConfig p = pipeline_config(c);
  EXPECT_TRUE(p.compensation.enabled);
  EXPECT_EQ(p.compensation.a_q40, 109951163);
  EXPECT_EQ(p.compensation.b_q40, -219902326);
  // A broken one is refused with the file named.
  std::ofstream(dir + "/broken.json") << R"({"a": 1e-4})";
  const std::string e = error_of({{"pipeline", {{"calibration", dir + "/broken.json"}}}});
  EXPECT_EQ(e.rfind("pipeline.calibration: ", 0), 0U) << e;
  EXPECT_NE(e.find("broken.json"), std::string::npos) << e;
  // Absolute paths stay as they are.
  EXPECT_EQ(parse_config({{"output", {{"records", "/var/lib/rlg-gyrod/r.csv"}}}}, dir).records, "/var/lib/rlg-gyrod/r.csv");
}

TEST(GyrodConfig, FrameBitsMatchTheCanFrameFormat) {
  // Classic 8-byte data frame, standard id: 111 bits before stuffing
  // (44 + 64 + 3 IFS), at most 24 stuff bits: 135.
  rlg::fw::can::Frame f;
  f.len = 8;
  EXPECT_EQ(frame_bits(f).nominal, 135U);
  EXPECT_EQ(frame_bits(f).data, 0U);
  f.len = 0;
  EXPECT_EQ(frame_bits(f).nominal, 34U + 8U + 13U);  // 34 stuffed bits, 8 stuff bits, 13 fixed
  // FD 48 bytes with BRS: 17 arbitration bits (+4 stuff) and 13 tail bits
  // nominal; ESI, DLC, 384 data bits (+97 stuff), stuff count 4, CRC-21 and
  // its 7 fixed stuff bits at the data rate.
  f.len = 48;
  f.flags = rlg::fw::can::kFlagFd | rlg::fw::can::kFlagBrs;
  EXPECT_EQ(frame_bits(f).nominal, 34U);
  EXPECT_EQ(frame_bits(f).data, 389U + 97U + 4U + 21U + 7U);
}

TEST(GyrodConfig, BusLoadOfTheRecordTraffic) {
  GyrodConfig c;
  c.can_bitrate = 1'000'000;
  c.output_rate_hz = 100;
  // Seven record frames and a NODE_STATUS, 135 bits each, 100 times a second.
  EXPECT_NEAR(can_bus_load(c), 8 * 135 * 100 / 1e6, 1e-12);
  c.output_rate_hz = 1000;
  c.can_bitrate = 500'000;
  EXPECT_NEAR(can_bus_load(c), 8 * 135 * 1000 / 5e5, 1e-12);  // 216 %: the daemon warns
  c.can_fd = true;
  c.can_data_bitrate = 2'000'000;
  // One 64-byte FD frame with BRS and a classic NODE_STATUS.
  const double fd = 34 / 5e5 + 678 / 2e6 + 135 / 5e5;
  EXPECT_NEAR(can_bus_load(c), fd * 1000, 1e-12);
}

}  // namespace

TEST(GyrodConfig, RealtimeSection) {
  const GyrodConfig c = parse_config({{"realtime", {{"policy", "fifo"}, {"priority", 80}, {"lock_memory", true}, {"cpu", 1}}}});
  EXPECT_EQ(c.sched_policy, rlg::hal::lnx::SchedPolicy::Fifo);
  EXPECT_EQ(c.sched_priority, 80U);
  EXPECT_TRUE(c.lock_memory);
  EXPECT_EQ(c.cpu, 1);
  const rlg::hal::lnx::RealtimeConfig r = realtime_config(c);
  EXPECT_EQ(r.policy, rlg::hal::lnx::SchedPolicy::Fifo);
  EXPECT_EQ(r.priority, 80);
  EXPECT_TRUE(r.lock_memory);
  EXPECT_EQ(r.cpu, 1);
  EXPECT_EQ(to_json(parse_config(to_json(c))), to_json(c));
  EXPECT_EQ(error_of({{"realtime", {{"policy", "fifo"}}}}),
            "realtime.priority: SCHED_FIFO needs a priority in [1, 99] (realtime.policy is \"fifo\")");
  EXPECT_EQ(error_of({{"realtime", {{"priority", 10}}}}),
            "realtime.priority: 10 is a SCHED_FIFO priority, but realtime.policy is \"other\" (set it to \"fifo\", or the priority to 0)");
  EXPECT_NE(error_of({{"realtime", {{"priority", 100}, {"policy", "fifo"}}}}).find("realtime.priority"), std::string::npos);
  EXPECT_NE(error_of({{"realtime", {{"policy", "rr"}}}}).find("realtime.policy"), std::string::npos);
  EXPECT_NE(error_of({{"realtime", {{"cpu", -2}}}}).find("realtime.cpu"), std::string::npos);
}
