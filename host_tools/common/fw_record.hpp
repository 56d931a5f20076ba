// A firmware output record as the host tools hold it (fixed point to units).
#pragma once

#include "records.hpp"
#include "rlg/fw/output_record.hpp"

namespace rlg::host {

/// Counts and sample units from the firmware's Q.24 / Q.16 fields; t_end in s at `fs_hz`.
inline Record from_firmware(const fw::OutputRecord& r, double fs_hz) {
  return {r.sequence,
          static_cast<double>(r.end_sample) / fs_hz,
          static_cast<double>(r.x_q24) / 16777216.0,
          static_cast<double>(r.y_q16) / 65536.0,
          static_cast<double>(r.z_q16) / 65536.0,
          static_cast<double>(r.g_q24) / 16777216.0,
          r.status,
          r.crossings};
}

}  // namespace rlg::host
