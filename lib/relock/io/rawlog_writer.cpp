#include "relock/io/rawlog_writer.h"

#include <mrpt/io/CFileGZOutputStream.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservationComment.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/serialization/CArchive.h>

#include <filesystem>
#include <optional>
#include <sstream>

#include "relock/core/error.h"
#include "relock/core/interrupt.h"
#include "relock/io/mrpt_motion_noise.h"
#include "relock/io/observation_rfid_phase.h"

namespace relock::io {

void MotionModelOptions::bind(core::IniSection& s) {
  s.add("model", model, "gaussian | thrun: the odometry noise written into each action")
      .add("a1", a1, "gaussian: m of xy std per m travelled")
      .add("a2", a2, "gaussian: m of xy std per deg turned")
      .add("a3", a3, "gaussian: deg of yaw std per m travelled")
      .add("a4", a4, "gaussian: deg of yaw std per deg turned")
      .add("min_std_xy", min_std_xy, "gaussian: m of xy std added to every action")
      .add_degrees("min_std_yaw_deg", min_std_yaw, "gaussian: yaw std added to every action")
      .add("thrun_a1", thrun_a1, "thrun: deg of rotation std per deg rotated")
      .add("thrun_a2", thrun_a2, "thrun: deg of rotation std per m travelled")
      .add("thrun_a3", thrun_a3, "thrun: m of translation std per m travelled")
      .add("thrun_a4", thrun_a4, "thrun: m of translation std per deg rotated")
      .add("thrun_std_xy", thrun_std_xy, "thrun: m of xy std added")
      .add_degrees("thrun_std_yaw_deg", thrun_std_yaw, "thrun: yaw std added")
      .add("thrun_samples", thrun_samples, "thrun: samples stored per action");
}

void MotionModelOptions::validate(const std::string& src) const {
  const auto bad = [&](const std::string& key, const std::string& why) {
    throw Error(src + ": [motion_model] " + key + ": " + why);
  };
  if (model != "gaussian" && model != "thrun") bad("model", "'" + model + "' is neither gaussian nor thrun");
  const std::pair<const char*, double> noise[] = {
      {"a1", a1}, {"a2", a2}, {"a3", a3}, {"a4", a4}, {"min_std_xy", min_std_xy}, {"min_std_yaw_deg", min_std_yaw},
      {"thrun_a1", thrun_a1}, {"thrun_a2", thrun_a2}, {"thrun_a3", thrun_a3}, {"thrun_a4", thrun_a4},
      {"thrun_std_xy", thrun_std_xy}, {"thrun_std_yaw_deg", thrun_std_yaw}};
  for (const auto& [key, v] : noise)
    if (!(v >= 0) || !std::isfinite(v)) bad(key, "must be a number >= 0");
  if (model == "gaussian" && !(min_std_xy > 0 && min_std_yaw > 0))
    bad("min_std_xy", "min_std_xy and min_std_yaw_deg must be > 0: a zero-noise action has a singular covariance");
  if (thrun_samples < 1) bad("thrun_samples", "must be at least 1");
}

namespace {

// MRPT's units: Thrun's alfa1 rad/rad, alfa2 rad/m, alfa4 m/rad (the
// Gaussian model's: mrpt_gaussian_motion).
mrpt::obs::CActionRobotMovement2D::TMotionModelOptions mrpt_motion_model(const MotionModelOptions& m) {
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions o;
  const double per_deg = 180.0 / M_PI, deg = M_PI / 180.0;
  o.modelSelection =
      m.model == "thrun" ? mrpt::obs::CActionRobotMovement2D::mmThrun : mrpt::obs::CActionRobotMovement2D::mmGaussian;
  o.gaussianModel = mrpt_gaussian_motion(m.a1, m.a2, m.a3, m.a4, m.min_std_xy, m.min_std_yaw);
  o.thrunModel.nParticlesCount = m.thrun_samples;
  o.thrunModel.alfa1_rot_rot = static_cast<float>(m.thrun_a1);
  o.thrunModel.alfa2_rot_trans = static_cast<float>(m.thrun_a2 * deg);
  o.thrunModel.alfa3_trans_trans = static_cast<float>(m.thrun_a3);
  o.thrunModel.alfa4_trans_rot = static_cast<float>(m.thrun_a4 * per_deg);
  o.thrunModel.additional_std_XY = static_cast<float>(m.thrun_std_xy);
  o.thrunModel.additional_std_phi = static_cast<float>(m.thrun_std_yaw);
  return o;
}

}  // namespace

struct RawlogWriter::Impl {
  std::string path, tmp;
  RawlogFormat format;
  ActionOptions actions;
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motion;
  mrpt::io::CFileGZOutputStream file;
  mrpt::serialization::CArchive::UniquePtr archive;
  bool closed = false;
  // Actions-observations: the pending pair, complete when the next odometry
  // arrives; its action is the motion from action_start to last_odo, made
  // of pending_samples odometry samples. A complete pair is held back by
  // one, so that close() can put the note into the last frame with a scan.
  std::optional<core::OdometrySample> last_odo;
  core::Pose2D action_start;
  mrpt::obs::CActionCollection pending_action, held_action;
  mrpt::obs::CSensoryFrame pending_frame, held_frame;
  bool pending = false, held = false;
  std::size_t pending_samples = 0;
  std::size_t actions_written = 0, steps_merged = 0, odometry_interpolated = 0, trailing_dropped = 0;
  std::string note;
  mrpt::Clock::time_point last_time{};

  void write_held() {
    if (!held) return;
    if (held_action.size() > 0) ++actions_written;
    *archive << held_action << held_frame;
    held_action.clear();
    held_frame.clear();
    held = false;
  }
  void flush_pair() {
    if (!pending) return;
    write_held();
    std::swap(held_action, pending_action);
    std::swap(held_frame, pending_frame);
    held = true;
    pending = false;
    pending_samples = 0;
  }
};

RawlogWriter::RawlogWriter(const std::string& path, RawlogFormat format, int compression_level,
                           const ActionOptions& actions)
    : impl_(std::make_unique<Impl>()) {
  register_mrpt_classes();
  actions.motion.validate("motion model");
  impl_->actions = actions;
  impl_->motion = mrpt_motion_model(actions.motion);
  impl_->path = path;
  impl_->tmp = path + ".tmp";
  impl_->format = format;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  if (!impl_->file.open(impl_->tmp, compression_level)) throw Error(path + ": cannot write");
  impl_->archive = mrpt::serialization::archiveUniquePtrFrom(impl_->file);
}

RawlogWriter::~RawlogWriter() {
  if (!impl_->closed) {
    impl_->archive.reset();
    impl_->file.close();
    std::error_code ec;
    std::filesystem::remove(impl_->tmp, ec);
  }
}

void RawlogWriter::add_odometry(const core::OdometrySample& s, const std::string& label) {
  throw_if_interrupted();
  const auto ts = mrpt::Clock::fromDouble(s.t);
  impl_->last_time = std::max(impl_->last_time, ts);
  if (impl_->format == RawlogFormat::kObservationsOnly) {
    auto obs = std::make_shared<mrpt::obs::CObservationOdometry>();
    obs->timestamp = ts;
    obs->sensorLabel = label;
    obs->odometry = mrpt::poses::CPose2D(s.pose.x, s.pose.y, s.pose.yaw);
    *impl_->archive << *obs;
    return;
  }
  auto& m = *impl_;
  if (m.actions.one_step_per_frame && m.pending && m.pending_frame.empty() && m.pending_action.size() > 0) {
    // No observation since this action began: extend it instead of writing a step without one.
    m.pending_action.clear();
    ++m.steps_merged;
  } else {
    m.flush_pair();
    m.action_start = m.last_odo ? m.last_odo->pose : s.pose;
  }
  const core::Pose2D& a = m.action_start;
  const mrpt::poses::CPose2D inc =
      mrpt::poses::CPose2D(s.pose.x, s.pose.y, s.pose.yaw) - mrpt::poses::CPose2D(a.x, a.y, a.yaw);
  mrpt::obs::CActionRobotMovement2D act;
  act.timestamp = ts;
  act.computeFromOdometry(inc, m.motion);
  m.pending_action.insert(act);
  m.pending = true;
  ++m.pending_samples;
  m.last_odo = s;
}

void RawlogWriter::add_observation(const std::shared_ptr<mrpt::obs::CObservation>& obs) {
  throw_if_interrupted();
  impl_->last_time = std::max(impl_->last_time, obs->timestamp);
  if (impl_->format == RawlogFormat::kObservationsOnly) {
    *impl_->archive << *obs;
    return;
  }
  impl_->pending_frame.insert(obs);
  impl_->pending = true;
}

void RawlogWriter::add_interpolated_odometry(const core::OdometrySample& s, const std::string& label) {
  add_odometry(s, label);
  ++impl_->odometry_interpolated;
}

void RawlogWriter::set_note(const std::string& text) { impl_->note = text; }
std::size_t RawlogWriter::actions_written() const { return impl_->actions_written; }
std::size_t RawlogWriter::steps_merged() const { return impl_->steps_merged; }
std::size_t RawlogWriter::odometry_interpolated() const { return impl_->odometry_interpolated; }
std::size_t RawlogWriter::trailing_odometry_dropped() const { return impl_->trailing_dropped; }

void RawlogWriter::close() {
  if (impl_->closed) return;
  auto& m = *impl_;
  if (m.format == RawlogFormat::kActionsObservations && m.actions.one_step_per_frame && m.pending &&
      m.pending_frame.empty() && m.held) {
    // Odometry after the last observation would be a step without one.
    m.trailing_dropped = m.pending_samples;
    m.steps_merged -= m.pending_samples - 1;
    m.pending_action.clear();
    m.pending = false;
  }
  if (!m.note.empty()) {
    auto c = std::make_shared<mrpt::obs::CObservationComment>();
    c->timestamp = m.last_time;
    c->text = kNoteMarker + m.note;
    if (m.format == RawlogFormat::kObservationsOnly) {
      *m.archive << *c;
    } else {
      const std::size_t steps = m.actions_written + (m.held_action.size() > 0) + (m.pending_action.size() > 0);
      std::ostringstream extra;
      extra << "\n[actions]\n"
            << "steps = " << steps << "\n"
            << "steps_merged = " << m.steps_merged << "\n"
            << "odometry_interpolated_at_scans = " << m.odometry_interpolated << "\n"
            << "trailing_odometry_dropped = " << m.trailing_dropped << "\n"
            << "one_step_per_frame = " << (m.actions.one_step_per_frame ? "true" : "false") << "\n\n";
      MotionModelOptions motion = m.actions.motion;
      core::IniSection section("motion_model");
      motion.bind(section);
      section.save(extra);
      c->text += extra.str();
      // MRPT's apps read only action + frame pairs: the note rides in the last frame.
      if (!m.pending && m.held) {
        m.held_frame.insert(c);
      } else {
        m.pending_frame.insert(c);
        m.pending = true;
      }
    }
  }
  m.flush_pair();
  m.write_held();
  m.archive.reset();
  m.file.close();
  std::error_code ec;
  std::filesystem::rename(m.tmp, m.path, ec);
  if (ec) throw Error(m.path + ": cannot replace (" + ec.message() + ")");
  m.closed = true;
}

}  // namespace relock::io
