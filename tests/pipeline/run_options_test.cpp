#include "relock/pipeline/run_options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "relock/core/error.h"
#include "test_util.h"

namespace relock::pipeline {
namespace {
namespace fs = std::filesystem;

// Every run configuration shipped in config/ loads, validates and names files that exist.
TEST(RunOptions, EveryShippedRunConfigLoads) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(std::string(RELOCK_SOURCE_DIR) + "/config")) {
    if (e.path().extension() != ".ini") continue;
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    if (text.find("[input]") == std::string::npos) continue;  // not a run configuration
    SCOPED_TRACE(e.path().string());
    const RunOptions o = RunOptions::load(e.path().string());
    EXPECT_TRUE(fs::exists(o.input.rawlog));
    ++n;
  }
  EXPECT_GE(n, 1u);
}

std::string demo() { return std::string(RELOCK_SOURCE_DIR) + "/config/demo.ini"; }

TEST(RunOptions, SaveThenLoadGivesTheSameOptions) {
  RunOptions a = RunOptions::load(demo(), {"filter.particles=1234", "trackers.enabled=odometry"});
  EXPECT_EQ(a.filter.particles, 1234u);
  EXPECT_EQ(a.trackers.enabled, std::vector<std::string>{"odometry"});
  const std::string saved = test::temp_dir("run_options") + "/config.ini";
  a.save(saved);
  const RunOptions b = RunOptions::load(saved);
  EXPECT_EQ(b.input.rawlog, a.input.rawlog);
  EXPECT_EQ(b.input.map, a.input.map);
  EXPECT_EQ(b.input.initial_pose, a.input.initial_pose);
  EXPECT_EQ(b.trackers.enabled, a.trackers.enabled);
  EXPECT_EQ(b.filter.particles, a.filter.particles);
  EXPECT_EQ(b.filter.adaptive, a.filter.adaptive);
  EXPECT_EQ(b.tags.method, a.tags.method);
}

TEST(RunOptions, RfidSectionsSaveAndLoadSymmetrically) {
  RunOptions a = RunOptions::load(demo(), {"segment.length_m=0.2", "window.refit=rigid", "global_start.grid_m=0.5",
                                           "segment.odometry_std_yaw_deg=3", "window.odometry_covariance=propagated",
                                           "window.odometry_std_lateral_m=0.004", "window.output=smoothed",
                                           "window.odometry_huber=2.5"});
  const std::string saved = test::temp_dir("run_options_rfid") + "/config.ini";
  a.save(saved);
  const RunOptions b = RunOptions::load(saved);
  EXPECT_DOUBLE_EQ(b.rfid.segment.length_m, 0.2);
  EXPECT_EQ(b.rfid.window.refit, "rigid");
  EXPECT_DOUBLE_EQ(b.rfid.global.grid_m, 0.5);
  EXPECT_NEAR(b.rfid.segment.odometry_std_yaw, 3 * M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(b.rfid.segment.fit.read_correlation_m, a.rfid.segment.fit.read_correlation_m);
  EXPECT_EQ(b.rfid.window.odometry_covariance, "propagated");
  EXPECT_DOUBLE_EQ(b.rfid.window.odometry_std_lateral, 0.004);
  EXPECT_EQ(b.rfid.window.output, "smoothed");
  EXPECT_DOUBLE_EQ(b.rfid.window.odometry_huber, 2.5);
}

TEST(RunOptions, IsarSectionSavesAndLoadsSymmetrically) {
  RunOptions a = RunOptions::load(demo(), {"isar.step_m=0.2", "isar.heading_ranges_deg=3 6", "isar.prior=constant_velocity",
                                           "isar.refine_rigid_steps=true", "trackers.enabled=odometry isar"});
  const std::string saved = test::temp_dir("run_options_isar") + "/config.ini";
  a.save(saved);
  const RunOptions b = RunOptions::load(saved);
  EXPECT_DOUBLE_EQ(b.isar.step_m, 0.2);
  ASSERT_EQ(b.isar.heading_ranges().size(), 2u);
  EXPECT_NEAR(b.isar.heading_ranges()[1], 6 * M_PI / 180, 1e-12);
  EXPECT_EQ(b.isar.length_ranges(), a.isar.length_ranges());
  EXPECT_EQ(b.isar.prior, "constant_velocity");
  EXPECT_TRUE(b.isar.refine_rigid_steps);
  EXPECT_EQ(b.trackers.enabled, (std::vector<std::string>{"odometry", "isar"}));
}

std::string error_of(const std::string& path, const std::vector<std::string>& sets = {}) {
  try {
    RunOptions::load(path, sets);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RunOptions, BadInputNamesTheKey) {
  const std::string d = test::temp_dir("run_options_bad");
  const std::string rawlog = std::string(RELOCK_SOURCE_DIR) + "/rawlogs/mrpt_localization_demo.rawlog";
  const auto cfg = [&](const std::string& name, const std::string& extra) {
    return test::write_text(d + "/" + name, "[input]\nrawlog = " + rawlog + "\n" + extra);
  };
  EXPECT_NE(error_of(cfg("a.ini", "[filter]\nparticle = 10\n")).find("[filter] unknown key 'particle'"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("b.ini", "[filtre]\nparticles = 10\n")).find("unknown section [filtre]"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("c.ini", "[trackers]\nenabled = odometry sonar\n")).find("unknown tracker 'sonar'"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("d.ini", "[tags]\nmethod = magic\n")).find("[tags] method: unknown method 'magic'"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("e.ini", "map = nowhere.gridmap.gz\n")).find("[input] map: '"), std::string::npos);
  EXPECT_NE(error_of(cfg("f.ini", "initial_pose = 1 2\n")).find("initial_pose: '1 2'"), std::string::npos);
  EXPECT_NE(error_of(cfg("g.ini", "[filter]\nparticles = many\n")).find("[filter] particles: 'many'"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("g2.ini", "[filter]\nmotion_time_std_yaw_deg = -1\n"))
                .find("[filter] motion_time_std_yaw_deg: motion and initial noise must not be negative"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("g3.ini", "[filter]\nmotion_time_std_xy = -0.01\n")).find("[filter] motion_time_std_xy: "),
            std::string::npos);
  EXPECT_NE(error_of(test::write_text(d + "/h.ini", "[filter]\nparticles = 5\n")).find("[input] rawlog is required"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("i.ini", ""), {"filterparticles=3"}).find("expected Section.key=value"), std::string::npos);
  EXPECT_NE(error_of(cfg("j.ini", ""), {"filter.particle=3"}).find("unknown key 'particle'"), std::string::npos);
  EXPECT_NE(error_of(d + "/none.ini").find("none.ini: no such file"), std::string::npos);
  EXPECT_NE(error_of(cfg("k.ini", "[segment]\nlength_m = 0\n")).find("[segment] length_m must be > 0"), std::string::npos);
  EXPECT_NE(error_of(cfg("l.ini", "[window]\nrefit = maybe\n")).find("[window] refit: 'maybe'"), std::string::npos);
  EXPECT_NE(error_of(cfg("l2.ini", "[window]\nodometry_covariance = full\n")).find("[window] odometry_covariance: 'full'"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("l5.ini", "[window]\nodometry_huber = -3\n")).find("[window] odometry_huber must be >= 0"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("l3.ini", "[window]\noutput = later\n")).find("[window] output: 'later'"), std::string::npos);
  EXPECT_NE(error_of(cfg("l4.ini", "[window]\nodometry_std_lateral_m = -1\n")).find("[window] odometry_std_lateral_m must be >= 0"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("m.ini", "[global_start]\np_detect = 2\n")).find("[global_start] need 0 < p_false"),
            std::string::npos);
  EXPECT_NE(error_of(cfg("n.ini", "[segment]\nlength = 1\n")).find("[segment] unknown key 'length'"), std::string::npos);
  EXPECT_NE(error_of(cfg("o.ini", "[isar]\nlength_cells = 4\n")).find("[isar] length_cells must be odd"), std::string::npos);
  EXPECT_NE(error_of(cfg("p.ini", "[isar]\nlength_ranges_m = 0.01 x\n")).find("[isar] length_ranges_m: 'x' is not a number"),
            std::string::npos);
}

TEST(RunOptions, InitialPoseParses) {
  InputOptions in;
  core::Pose2D p;
  EXPECT_FALSE(in.parse_initial_pose(p));
  in.initial_pose = "0.5 1.0 90";
  ASSERT_TRUE(in.parse_initial_pose(p));
  EXPECT_DOUBLE_EQ(p.x, 0.5);
  EXPECT_NEAR(p.yaw, M_PI / 2, 1e-12);
}

}  // namespace
}  // namespace relock::pipeline
