#include "relock/rfid/tag_estimate.h"

#include <sstream>

#include "relock/rfid/tag_reads.h"

namespace relock::rfid {

std::string status_text(TagStatus status, const std::string& reason) {
  switch (status) {
    case TagStatus::kLocated: return "located";
    case TagStatus::kUnreliable: return "unreliable";
    default: return "not_located:" + (reason.empty() ? std::string("unknown") : reason);
  }
}

bool start_estimate(const TagReads& reads, std::size_t min_reads, double min_aperture, TagEstimate& est) {
  est.epc = reads.epc;
  est.n_reads = raw_read_count(reads);
  est.n_links = reads.links.size();
  est.status = TagStatus::kNotLocated;
  if (est.n_reads < min_reads) {
    est.reason = "too few reads (" + std::to_string(est.n_reads) + " < " + std::to_string(min_reads) + ")";
    return false;
  }
  const double extent = aperture_extent(reads);
  if (!(extent >= min_aperture)) {
    std::ostringstream os;
    os.precision(3);
    os << "read from one antenna position only (aperture " << extent << " m < " << min_aperture << " m)";
    est.reason = os.str();
    return false;
  }
  return true;
}

}  // namespace relock::rfid
