// Writes the candump logs the rlg-canlog program tests read, from a real
// firmware run (the firmware as a CAN node on the simulator), with the
// records CSV they must decode to and the frames as JSON for python-can:
//   classic.log, classic_expected.csv   3 s at 100 records/s, seven classic frames + status per record
//   fd.log, fd_expected.csv             2 s at 100 records/s, one FD frame + status per record
//   damaged.log                         classic.log with records 20-22 and 100 lost, a bit flipped in
//                                       the X frame of records 150 and 200 and in the status of 40
//   malformed.log                       six good lines, then a bad identifier on line 7
//   version3.log                        classic.log with records 200 on of protocol version 3
//   version1.log                        classic.log without its RLG_RECORD_SEQUENCE frames (as version 1 sent)
//   frames.json                         every frame of classic.log and fd.log (id, flags, data, time)
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "candump.hpp"
#include "fw_record.hpp"
#include "node_bus.hpp"
#include "records.hpp"

namespace can = rlg::fw::can;
using rlg::test::NodeBus;
using rlg::test::StampedFrame;

namespace {

void write_log(const std::filesystem::path& p, const std::vector<StampedFrame>& frames) {
  std::ofstream out(p);
  for (const auto& sf : frames) out << rlg::host::candump_line(sf.frame, sf.time_us, "can0") << "\n";
}

void write_csv(const std::filesystem::path& p, const NodeBus& nb) {
  std::ofstream out(p);
  out << rlg::host::kRecordsHeader << "\n";
  for (const auto& r : nb.records) out << rlg::host::record_line(rlg::host::from_firmware(r, nb.fs())) << "\n";
}

nlohmann::json frames_json(const std::vector<StampedFrame>& frames) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& sf : frames) {
    const can::Frame& f = sf.frame;
    std::string hex;
    char b[3];
    for (int i = 0; i < f.len; ++i) {
      std::snprintf(b, sizeof b, "%02X", f.data[i]);
      hex += b;
    }
    a.push_back({{"time_us", sf.time_us}, {"id", f.id}, {"extended", (f.flags & can::kFlagEff) != 0},
                 {"fd", (f.flags & can::kFlagFd) != 0}, {"brs", (f.flags & can::kFlagBrs) != 0}, {"dlc", f.len},
                 {"data", hex}});
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_canlog_fixture OUTPUT_DIR\n";
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);

  NodeBus classic(3.0, 100.0, can::FrameFormat::Classic);
  classic.advance(4.0);
  NodeBus fd(2.0, 100.0, can::FrameFormat::Fd);
  fd.advance(3.0);
  if (classic.init_status() != rlg::fw::Status::Ok || fd.init_status() != rlg::fw::Status::Ok ||
      classic.records.size() < 250) {
    std::cerr << "make_canlog_fixture: the firmware run failed\n";
    return 1;
  }
  write_log(dir / "classic.log", classic.bus);
  write_csv(dir / "classic_expected.csv", classic);
  write_log(dir / "fd.log", fd.bus);
  write_csv(dir / "fd_expected.csv", fd);

  const auto rec_of = rlg::test::record_of_frames(classic.bus);
  std::vector<StampedFrame> damaged;
  for (std::size_t i = 0; i < classic.bus.size(); ++i) {
    const std::size_t rec = rec_of[i];
    StampedFrame sf = classic.bus[i];
    if ((rec >= 20 && rec <= 22) || rec == 100) continue;
    if ((sf.frame.id == can::kIdX && (rec == 150 || rec == 200)) || (sf.frame.id == can::kIdNodeStatus && rec == 40)) {
      sf.frame.data[1] ^= 0x04;
    }
    damaged.push_back(sf);
  }
  write_log(dir / "damaged.log", damaged);

  write_log(dir / "version3.log", rlg::test::with_protocol_version(classic.bus, 200, 3));
  write_log(dir / "version1.log", rlg::test::without_sequence_frames(classic.bus));

  {
    std::ofstream out(dir / "malformed.log");
    for (int i = 0; i < 6; ++i) out << rlg::host::candump_line(classic.bus[static_cast<std::size_t>(i)].frame, classic.bus[static_cast<std::size_t>(i)].time_us, "can0") << "\n";
    out << "(1735689600.100000) can0 11G#0011223344556677\n";
  }
  nlohmann::json j = {{"classic.log", frames_json(classic.bus)}, {"fd.log", frames_json(fd.bus)}};
  std::ofstream(dir / "frames.json") << j.dump() << "\n";
  std::cout << "make_canlog_fixture: " << classic.records.size() << " classic and " << fd.records.size()
            << " FD records in " << dir.string() << "\n";
  return 0;
}
