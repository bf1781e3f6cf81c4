#include "relock/rfid/tag_localization.h"

#include <chrono>
#include <cmath>
#include <map>

#include "relock/core/error.h"
#include "relock/core/interrupt.h"

namespace relock::rfid {

TagMethod parse_tag_method(const std::string& name) {
  if (name == "relock") return TagMethod::kReLock;
  if (name == "holographic") return TagMethod::kHolographic;
  if (name == "fingerprint") return TagMethod::kFingerprint;
  throw Error("unknown tag localization method '" + name + "' (relock, holographic, fingerprint)");
}

std::vector<TagResult> locate_tags(const std::vector<core::RfidRead>& reads, const core::Trajectory& trajectory,
                                   const core::AntennaMounts& mounts, const core::TagMap& tags,
                                   const TagLocalizationOptions& o,
                                   const std::function<void(std::size_t, std::size_t)>& progress) {
  // The placing and compressing pass is timed as a whole and charged to
  // each tag in proportion to its raw reads.
  const auto t_assemble = std::chrono::steady_clock::now();
  std::map<std::string, std::size_t> raw_reads;
  auto per_tag = o.compress ? assemble_compressed_tag_reads(reads, trajectory, mounts, o.compression, &raw_reads)
                            : assemble_tag_reads(reads, trajectory, mounts);
  std::map<std::string, double> compress_seconds;
  if (o.compress) {
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_assemble).count();
    std::size_t n = 0;
    for (const auto& [epc, k] : raw_reads) n += k;
    for (const auto& [epc, k] : raw_reads) compress_seconds[epc] = n ? total * static_cast<double>(k) / n : 0.0;
  }
  std::vector<core::Tag> all = tags.tags();
  for (const auto& [epc, r] : per_tag)
    if (!tags.find(epc)) all.push_back({epc, std::nullopt, std::nullopt, std::nullopt, core::TagRole::kTarget});

  std::vector<std::pair<core::Tag, PhaseProfile>> references;
  const Fingerprinting fingerprinting(o.fingerprint);
  if (o.method == TagMethod::kFingerprint)
    for (const auto& t : all)
      if (t.role == core::TagRole::kReference)
        if (auto it = per_tag.find(t.epc); it != per_tag.end()) references.emplace_back(t, fingerprinting.profile(it->second));

  const PhaseReLock relock(o.relock);
  const Holographic holographic(o.holographic);
  std::vector<TagResult> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    throw_if_interrupted();
    const core::Tag& tag = all[i];
    TagResult res;
    res.tag = tag;
    const auto it = per_tag.find(tag.epc);
    const auto t0 = std::chrono::steady_clock::now();
    if (it == per_tag.end()) {
      res.estimate.epc = tag.epc;
      res.estimate.reason = "no reads";
    } else if (o.method == TagMethod::kReLock) {
      res.estimate = relock.locate(it->second, tag.z);
    } else if (o.method == TagMethod::kHolographic) {
      res.estimate = holographic.locate(it->second, tag.z.value_or(o.relock.default_height));
    } else {
      res.estimate = fingerprinting.locate(it->second, references, tag.z);
    }
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (const auto c = compress_seconds.find(tag.epc); c != compress_seconds.end()) res.seconds += c->second;
    out.push_back(std::move(res));
    if (progress) progress(i + 1, all.size());
  }
  return out;
}

std::optional<double> position_error(const core::Tag& tag, const Eigen::Vector3d& p) {
  if (!tag.has_xy()) return std::nullopt;
  const double dx = p.x() - *tag.x, dy = p.y() - *tag.y, dz = tag.z ? p.z() - *tag.z : 0.0;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

std::vector<io::TagResultRow> result_rows(const std::vector<TagResult>& results) {
  std::vector<io::TagResultRow> rows;
  for (const auto& r : results) {
    io::TagResultRow row;
    row.epc = r.tag.epc;
    row.role = core::to_string(r.tag.role);
    row.status = status_text(r.estimate.status, r.estimate.reason);
    row.n_reads = r.estimate.n_reads;
    if (r.estimate.status != TagStatus::kNotLocated) row.reason = r.estimate.reason;
    row.x_true = r.tag.x;
    row.y_true = r.tag.y;
    row.z_true = r.tag.z;
    if (r.estimate.status != TagStatus::kNotLocated) {
      row.x_est = r.estimate.position.x();
      row.y_est = r.estimate.position.y();
      row.z_est = r.estimate.position.z();
      row.residual = r.estimate.residual_rms;
      row.error = position_error(r.tag, r.estimate.position);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace relock::rfid
