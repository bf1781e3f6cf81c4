#include "relock/io/observation_rfid_phase.h"

#include <mrpt/core/exceptions.h>
#include <mrpt/core/initializer.h>
#include <mrpt/rtti/CObject.h>
#include <mrpt/serialization/CArchive.h>
#include <mrpt/system/datetime.h>

#include <ostream>

namespace relock::io {

IMPLEMENTS_SERIALIZABLE(CObservationRFIDPhase, mrpt::obs::CObservation, relock::io)

uint8_t CObservationRFIDPhase::serializeGetVersion() const { return 0; }

void CObservationRFIDPhase::serializeTo(mrpt::serialization::CArchive& out) const {
  out << timestamp << sensorLabel << sensorPoseOnRobot;
  out.WriteAs<uint32_t>(reads.size());
  for (const auto& r : reads)
    out << r.timestamp << r.epc << r.antenna_port << r.phase << r.rssi << r.freq;
  out.WriteAs<uint32_t>(antennas.size());
  for (const auto& a : antennas) out << a.port << a.pose_on_robot << a.beam_width;
}

namespace {

// The longest sensor label or EPC taken from a file: an EPC is at most 496
// bits (124 hex digits). A longer length is a corrupt count, refused before
// it is allocated.
constexpr uint32_t kMaxTextBytes = 4096;

// MRPT's string format (a uint32 length, then the bytes), its length checked.
std::string read_text(mrpt::serialization::CArchive& in, const char* what) {
  const auto n = in.ReadAs<uint32_t>();
  if (n > kMaxTextBytes)
    THROW_EXCEPTION_FMT("CObservationRFIDPhase: %s of %u bytes (corrupt length)", what, static_cast<unsigned>(n));
  std::string s(n, '\0');
  if (n) in.ReadBuffer(s.data(), n);
  return s;
}

}  // namespace

void CObservationRFIDPhase::serializeFrom(mrpt::serialization::CArchive& in, uint8_t version) {
  switch (version) {
    case 0: {
      // The counts come from the file: elements are read one by one, never
      // allocated up front, so that a corrupt count ends at the end of the
      // stream (an error), not in an allocation of what it claims.
      in >> timestamp;
      sensorLabel = read_text(in, "sensor label");
      in >> sensorPoseOnRobot;
      reads.clear();
      for (uint32_t i = 0, n = in.ReadAs<uint32_t>(); i < n; ++i) {
        Read r;
        in >> r.timestamp;
        r.epc = read_text(in, "EPC");
        in >> r.antenna_port >> r.phase >> r.rssi >> r.freq;
        reads.push_back(std::move(r));
      }
      antennas.clear();
      for (uint32_t i = 0, n = in.ReadAs<uint32_t>(); i < n; ++i) {
        Antenna a;
        in >> a.port >> a.pose_on_robot >> a.beam_width;
        antennas.push_back(a);
      }
    } break;
    default:
      MRPT_THROW_UNKNOWN_SERIALIZATION_VERSION(version);
  }
}

void CObservationRFIDPhase::getDescriptionAsText(std::ostream& o) const {
  CObservation::getDescriptionAsText(o);
  o << "RFID phase reads: " << reads.size() << "\n";
  for (const auto& a : antennas)
    o << "Antenna port " << a.port << " at " << a.pose_on_robot.asString() << ", beam width "
      << a.beam_width * 180.0 / M_PI << " deg\n";
  for (const auto& r : reads)
    o << mrpt::system::dateTimeLocalToString(r.timestamp) << " port " << r.antenna_port << " "
      << r.epc << " phase " << r.phase << " rad, " << r.rssi << " dBm, " << r.freq << " Hz\n";
}

void register_mrpt_classes() { mrpt::rtti::registerClass(CLASS_ID(CObservationRFIDPhase)); }

}  // namespace relock::io

MRPT_INITIALIZER(relock_register_mrpt_classes) { relock::io::register_mrpt_classes(); }
