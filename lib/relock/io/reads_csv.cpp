#include "relock/io/reads_csv.h"

#include <cmath>
#include <iomanip>

#include "relock/io/csv.h"

namespace relock::io {

std::vector<core::RfidRead> read_reads_csv(const std::string& path) {
  CsvReader csv(path);
  const auto c_t = csv.column("t"), c_epc = csv.column("epc"), c_ant = csv.column("antenna"),
             c_phase = csv.column("phase_rad"), c_rssi = csv.column("rssi_dbm"),
             c_freq = csv.column("freq_hz");
  std::vector<core::RfidRead> reads;
  while (csv.next_row()) {
    core::RfidRead r;
    r.t = csv.number(c_t);
    r.epc = csv.field(c_epc);
    if (r.epc.empty()) csv.fail("empty epc");
    const long port = csv.integer(c_ant);
    // Reader ports are small numbers; a value that an int cannot hold would
    // otherwise wrap round to another port.
    if (port < 0 || port > 65535) csv.fail("antenna " + csv.field(c_ant) + " is not a reader port (0..65535)");
    r.antenna = static_cast<int>(port);
    r.phase = csv.number(c_phase);
    if (r.phase < 0.0 || r.phase >= 2.0 * M_PI)
      csv.fail("phase_rad " + csv.field(c_phase) + " is outside [0, 2*pi)");
    r.rssi = csv.number(c_rssi);
    r.freq = csv.number(c_freq);
    if (!(r.freq > 0.0)) csv.fail("freq_hz " + csv.field(c_freq) + " is not positive");
    if (!reads.empty() && r.t < reads.back().t)
      csv.fail("time goes backwards (t=" + csv.field(c_t) + " after a later read)");
    reads.push_back(std::move(r));
  }
  return reads;
}

void write_reads_csv(const std::string& path, const std::vector<core::RfidRead>& reads) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n";
    for (const auto& r : reads)
      out << exact_decimal(r.t) << ',' << r.epc << ',' << r.antenna << ',' << exact_decimal(r.phase) << ','
          << exact_decimal(r.rssi) << ',' << exact_decimal(r.freq) << '\n';
  });
}

}  // namespace relock::io
