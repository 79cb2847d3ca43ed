// calib/: board detection on rendered images, hand-eye in both setups against truth,
// covariance, outlier views, degeneracy, and the calibration file formats.
#include <gtest/gtest.h>

#include <filesystem>

#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/calib/hand_eye_check.hpp"
#include "pomona/calib/hand_eye_diagnosis.hpp"
#include "pomona/calib/hand_eye_planning.hpp"
#include "pomona/error.hpp"
#include "pomona/io/board_yaml.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/calib_set_dir.hpp"
#include "pomona/sim/calib_set.hpp"
#include "test_util.hpp"

using namespace pomona;

TEST(Board, DetectedCornersAndPoseMatchTheRenderedTruth) {
  sim::CalibSetOptions o;
  o.n_views = 3;
  const sim::CalibSet set = sim::generateCalibSet(o);
  for (int v = 0; v < 3; ++v) {
    const ColorImage im = sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[v], 2.0, 7 + v);
    const calib::BoardObservation ob = calib::detectBoard(im, set.board, set.K);
    ASSERT_TRUE(ob.found) << ob.reason;
    ASSERT_EQ(ob.corners_px.size(), 54u);
    EXPECT_LT(calib::translationError(ob.T_camera_board, set.T_camera_board_true[v]), 0.002);
    EXPECT_LT(calib::rotationError(ob.T_camera_board, set.T_camera_board_true[v]), 0.005);
    EXPECT_LT(ob.pnp_rms_px, 0.5);
  }
  // A wrong board size is not found, with a reason.
  calib::BoardDefinition wrong = set.board;
  wrong.cols = 7;
  const ColorImage im = sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[0], 2.0, 1);
  const auto miss = calib::detectBoard(im, wrong, set.K);
  EXPECT_FALSE(miss.found);
  EXPECT_NE(miss.reason.find("7x6"), std::string::npos);
}

class HandEyeBothModes : public ::testing::TestWithParam<calib::HandEyeMode> {};

TEST_P(HandEyeBothModes, RecoversTruthWithHonestSigmas) {
  int covered = 0;
  const int trials = 20;
  for (int t = 0; t < trials; ++t) {
    sim::CalibSetOptions o;
    o.mode = GetParam();
    o.seed = 200 + static_cast<std::uint64_t>(t);
    const sim::CalibSet set = sim::generateCalibSet(o);
    calib::HandEyeOptions ho;
    ho.mode = o.mode;
    const calib::HandEyeResult r = calib::solveHandEye(set.views, set.K, ho);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_LT(calib::rotationError(r.X, set.X_true), 0.015);  // ~0.2 deg median at this noise
    EXPECT_LT(calib::translationError(r.X, set.X_true), 0.03);
    const Eigen::Vector3d dr = calib::rotationVector(r.X.linear()) - calib::rotationVector(set.X_true.linear());
    const Eigen::Vector3d dt = r.X.translation() - set.X_true.translation();
    covered += (dr.cwiseAbs().array() <= 3 * r.sigma_rotation_rad.array()).all() &&
               (dt.cwiseAbs().array() <= 3 * r.sigma_translation_m.array()).all();
  }
  EXPECT_GE(covered, trials * 9 / 10);  // 96 % over 300 trials in bench_handeye
}

TEST_P(HandEyeBothModes, NoiseFreeIsExact) {
  sim::CalibSetOptions o;
  o.mode = GetParam();
  o.robot_rotation_noise_rad = o.robot_translation_noise_m = o.camera_rotation_noise_rad =
      o.camera_translation_noise_m = 0;
  const sim::CalibSet set = sim::generateCalibSet(o);
  for (auto obj : {calib::HandEyeObjective::pose, calib::HandEyeObjective::reprojection}) {
    calib::HandEyeOptions ho;
    ho.mode = o.mode;
    ho.objective = obj;
    const auto r = calib::solveHandEye(set.views, set.K, ho);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_LT(calib::rotationError(r.X, set.X_true), 1e-6);
    EXPECT_LT(calib::translationError(r.X, set.X_true), 1e-6);
    EXPECT_LT(calib::translationError(r.Y, set.Y_true), 1e-6);
  }
}

TEST(HandEye, NoiseModelTellsRobotFromCameraError) {
  // Eye-in-hand, 40 views: gripper rotation error swings the board through the ~0.5 m lever arm,
  // which the board pose's own rotation error does not; the fit must tell them apart.
  struct Case {
    double robot_r, robot_t, cam_r, cam_t;
  };
  for (const Case c : {Case{0.002, 0.001, 0, 0}, Case{0, 0, 0.002, 0.005}}) {
    sim::CalibSetOptions o;
    o.n_views = 40;
    o.seed = 77;
    o.robot_rotation_noise_rad = c.robot_r, o.robot_translation_noise_m = c.robot_t;
    o.camera_rotation_noise_rad = c.cam_r, o.camera_translation_noise_m = c.cam_t;
    const sim::CalibSet set = sim::generateCalibSet(o);
    const calib::HandEyeResult r = calib::solveHandEye(set.views, set.K, {});
    ASSERT_TRUE(r.ok) << r.reason;
    const double trans = std::hypot(c.robot_t, c.cam_t);
    EXPECT_NEAR(r.noise.robot_rotation_rad, c.robot_r, 0.0007) << "robot " << c.robot_r << " camera " << c.cam_r;
    EXPECT_NEAR(r.noise.camera_rotation_rad, c.cam_r, 0.0007) << "robot " << c.robot_r << " camera " << c.cam_r;
    EXPECT_NEAR(r.noise.translation_m, trans, 0.35 * trans);
    EXPECT_LT(r.noise.corner_px, 1e-3);  // corners projected from the board pose itself
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, HandEyeBothModes,
                         ::testing::Values(calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand));

TEST(HandEye, OutlierViewIsRejected) {
  sim::CalibSetOptions o;
  o.n_views = 12;
  sim::CalibSet set = sim::generateCalibSet(o);
  // A mis-paired pose: view 3 gets view 7's robot pose.
  set.views[3].T_base_gripper = set.views[7].T_base_gripper;
  calib::HandEyeOptions ho;
  const auto r = calib::solveHandEye(set.views, set.K, ho);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_FALSE(r.views[3].used);
  EXPECT_EQ(r.views_used, 11);
  EXPECT_LT(calib::rotationError(r.X, set.X_true), 0.015);
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("view_03") != std::string::npos;
  EXPECT_TRUE(warned);
}

// Issue 14: the reprojection objective says when it is the wrong model (pose errors dominate),
// and keeps quiet when the corners are the only error.
TEST(HandEye, ReprojectionObjectiveWarnsWhenPoseErrorsDominate) {
  calib::HandEyeOptions ho;
  ho.objective = calib::HandEyeObjective::reprojection;
  auto warned = [](const calib::HandEyeResult& r) {
    for (const auto& w : r.warnings)
      if (w.find("--objective reprojection") != std::string::npos) return true;
    return false;
  };
  sim::CalibSetOptions o;  // robot 1 mrad / 1 mm, board pose 2 mrad / 5 mm
  const auto r = calib::solveHandEye(sim::generateCalibSet(o).views, sim::generateCalibSet(o).K, ho);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_TRUE(warned(r));
  o.robot_rotation_noise_rad = o.robot_translation_noise_m = 0;
  o.camera_pose_by_pnp = true, o.pixel_noise_px = 0.5;
  const auto quiet = calib::solveHandEye(sim::generateCalibSet(o).views, sim::generateCalibSet(o).K, ho);
  ASSERT_TRUE(quiet.ok) << quiet.reason;
  EXPECT_FALSE(warned(quiet));
}

// Issue 14: two views with 5 cm / 5 deg pose errors are both rejected (one at a time), each with
// its reason, and the result is as good as without them.
TEST(HandEye, OutliersAreRejectedUntilNoneIsLeft) {
  sim::CalibSetOptions o;
  o.n_views = 12;
  o.camera_rotation_noise_rad = 0.0005, o.camera_translation_noise_m = 0.0005;
  sim::CalibSet set = sim::generateCalibSet(o);
  for (int v : {2, 8}) {
    set.views[v].T_base_gripper.translation() += Eigen::Vector3d(0.025, -0.025, 0.025) * (v == 2 ? 1 : -1);  // 4.3 cm
    set.views[v].T_base_gripper.linear() =
        set.views[v].T_base_gripper.linear() * calib::rotationFromVector({0.0872, 0, 0});
  }
  const auto r = calib::solveHandEye(set.views, set.K, {});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_FALSE(r.views[2].used);
  EXPECT_FALSE(r.views[8].used);
  EXPECT_EQ(r.views_used, 10);
  int reasons = 0;
  for (const auto& w : r.warnings)
    reasons += w.find("rejected: its board pose disagrees with the robot's") != std::string::npos;
  EXPECT_EQ(reasons, 2);
  EXPECT_LT(calib::translationError(r.X, set.X_true), 0.004);
  EXPECT_LT(calib::rotationError(r.X, set.X_true), 0.004);
  // A clean set loses no view.
  o.seed = 2;
  const auto clean = calib::solveHandEye(sim::generateCalibSet(o).views, set.K, {});
  ASSERT_TRUE(clean.ok);
  EXPECT_EQ(clean.views_used, 12);
}

// Issue 14: the installer's mistakes are named, the right fit is not questioned.
class HandEyeMistakes : public ::testing::TestWithParam<calib::HandEyeMode> {};

TEST_P(HandEyeMistakes, EachMistakeIsNamed) {
  sim::CalibSetOptions o;
  o.mode = GetParam();
  o.n_views = 12;
  o.camera_rotation_noise_rad = 0.0005, o.camera_translation_noise_m = 0.0005;
  o.seed = 21;
  const sim::CalibSet set = sim::generateCalibSet(o);
  calib::HandEyeOptions ho;
  ho.mode = o.mode;
  auto diagnose = [&](const std::vector<calib::HandEyeView>& views, const calib::HandEyeOptions& opts,
                      const std::vector<Pose>& rows = {}, const std::vector<int>& view_rows = {}) {
    const auto r = calib::solveHandEye(views, set.K, opts);
    return calib::diagnoseHandEye(views, set.K, opts, r, rows, view_rows);
  };
  const auto good = diagnose(set.views, ho);
  EXPECT_TRUE(good.plausible) << good.why;
  EXPECT_TRUE(good.alternatives.empty());

  auto expectNamed = [](const calib::HandEyeDiagnosis& d, calib::PoseMistake m, const std::string& advice) {
    EXPECT_FALSE(d.plausible);
    ASSERT_GE(d.best, 0) << d.message;
    EXPECT_EQ(d.alternatives[static_cast<size_t>(d.best)].mistake, m) << d.message;
    EXPECT_LT(d.alternatives[static_cast<size_t>(d.best)].rms_px, 3.0) << d.message;
    EXPECT_NE(d.message.find(advice), std::string::npos) << d.message;
  };
  // The other mode.
  calib::HandEyeOptions wrong = ho;
  wrong.mode =
      o.mode == calib::HandEyeMode::eye_in_hand ? calib::HandEyeMode::eye_to_hand : calib::HandEyeMode::eye_in_hand;
  expectNamed(
      diagnose(set.views, wrong), calib::PoseMistake::other_mode,
      o.mode == calib::HandEyeMode::eye_in_hand ? "rerun with --mode eye-in-hand" : "rerun with --mode eye-to-hand");
  // Inverted poses.
  auto views = set.views;
  for (auto& v : views) v.T_base_gripper = v.T_base_gripper.inverse();
  expectNamed(diagnose(views, ho), calib::PoseMistake::inverted_poses, "--poses-inverted");
  // Quaternions written w x y z into the x y z w columns: read back as (x, y, z, w) = (w, x, y, z).
  views = set.views;
  for (auto& v : views) {
    const Eigen::Quaterniond q(v.T_base_gripper.linear());
    v.T_base_gripper.linear() = Eigen::Quaterniond(q.z(), q.w(), q.x(), q.y()).normalized().toRotationMatrix();
    EXPECT_LT(
        calib::rotationError(calib::reinterpretRobotPose(v.T_base_gripper, calib::PoseMistake::quaternion_wxyz),
                             Pose(Pose::Identity()) * Pose(Eigen::Translation3d(v.T_base_gripper.translation()) * q)),
        1e-9);
  }
  expectNamed(diagnose(views, ho), calib::PoseMistake::quaternion_wxyz, "--quaternion-order wxyz");
  // Millimetres.
  views = set.views;
  for (auto& v : views) v.T_base_gripper.translation() *= 1000;
  expectNamed(diagnose(views, ho), calib::PoseMistake::millimetres, "--poses-unit mm");
  // Images paired one pose row off: row i holds view i+1's pose.
  std::vector<Pose> rows;
  std::vector<int> view_rows;
  views = set.views;
  for (size_t i = 0; i < views.size(); ++i) rows.push_back(set.views[(i + 1) % views.size()].T_base_gripper);
  for (size_t i = 0; i < views.size(); ++i) views[i].T_base_gripper = rows[i], view_rows.push_back(static_cast<int>(i));
  const auto shifted = diagnose(views, ho, rows, view_rows);
  expectNamed(shifted, calib::PoseMistake::pairing_shift, "paired 1 row off");
  EXPECT_EQ(shifted.alternatives[static_cast<size_t>(shifted.best)].pairing_shift, -1);
  // Noise no sensor has, and no mistake explains it: said so, nothing suggested.
  views = set.views;
  sim::CalibSetOptions junk = o;
  junk.seed = 99;
  const auto other = sim::generateCalibSet(junk);
  for (size_t i = 0; i < views.size(); ++i)
    views[i].T_camera_board = other.views[(i * 5) % views.size()].T_camera_board,
    views[i].corners_px = other.views[(i * 5) % views.size()].corners_px;
  const auto nonsense = diagnose(views, ho);
  EXPECT_FALSE(nonsense.plausible);
  EXPECT_EQ(nonsense.best, -1);
  EXPECT_NE(nonsense.message.find("none of the usual mistakes"), std::string::npos) << nonsense.message;
}

INSTANTIATE_TEST_SUITE_P(Modes, HandEyeMistakes,
                         ::testing::Values(calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand));

// Issue 14: suggested next poses are feasible (board in view, gripper in the workspace) and
// shrink the sigma of X more than random feasible ones, as predicted and as solved.
TEST(HandEyePlanning, SuggestedPosesBeatRandomOnes) {
  std::vector<double> ratio;
  for (std::uint64_t seed : {31, 32, 33, 34, 35}) {
    sim::CalibSetOptions o;
    o.n_views = 6;
    o.camera_pose_by_pnp = true, o.pixel_noise_px = 0.3;
    o.seed = seed;
    const sim::CalibSet set = sim::generateCalibSet(o);
    const auto r6 = calib::solveHandEye(set.views, set.K, {});
    ASSERT_TRUE(r6.ok) << r6.reason;
    calib::PosePlanOptions po = calib::workspaceAround(set.views, {});
    po.seed = seed;
    const auto candidates = calib::candidatePoses(o.mode, r6.X, r6.Y, set.K, set.board, po);
    ASSERT_GE(candidates.size(), 100u);
    const auto next = calib::suggestNextPoses(set.views, r6, set.K, set.board, 4, po, candidates);
    ASSERT_EQ(next.size(), 4u);
    std::vector<Pose> with_next = set.T_base_gripper_true, with_random = set.T_base_gripper_true;
    for (size_t k = 0; k < 4; ++k) {
      // Feasible: inside the workspace, and the whole board in the image at the true geometry.
      const Eigen::Vector3d t = next[k].T_base_gripper.translation();
      EXPECT_TRUE((t.array() >= po.workspace_min.array()).all() && (t.array() <= po.workspace_max.array()).all());
      const Pose C = set.X_true.inverse() * next[k].T_base_gripper.inverse() * set.Y_true;
      for (const auto& p : set.board.objectPoints()) {
        const Eigen::Vector2d uv = set.K.project(C * p);
        EXPECT_TRUE(uv.x() > 0 && uv.y() > 0 && uv.x() < set.K.width && uv.y() < set.K.height);
      }
      with_next.push_back(next[k].T_base_gripper);
      with_random.push_back(candidates[candidates.size() / 5 * k].T_base_gripper);
      if (k > 0) {
        EXPECT_LE(next[k].sigma_translation_m.norm(), next[k - 1].sigma_translation_m.norm() + 1e-12);
      }
    }
    Eigen::Vector3d st_next, st_random;
    calib::predictedSigmas(o.mode, set.X_true, set.Y_true, set.K, set.board, with_next, {}, &st_next, nullptr);
    calib::predictedSigmas(o.mode, set.X_true, set.Y_true, set.K, set.board, with_random, {}, &st_random, nullptr);
    ratio.push_back(st_next.norm() / st_random.norm());
    // Observed and solved: the suggested set's solver sigma is below the 6-view one.
    auto views = set.views;
    for (size_t k = 0; k < 4; ++k)
      views.push_back(sim::observeCalibView(set, next[k].T_base_gripper, o, seed * 7 + k, "n"));
    const auto r10 = calib::solveHandEye(views, set.K, {});
    ASSERT_TRUE(r10.ok);
    EXPECT_LT(r10.sigma_translation_m.norm(), 0.85 * r6.sigma_translation_m.norm());
  }
  std::sort(ratio.begin(), ratio.end());
  EXPECT_LT(ratio[2], 0.8);
  // A full plan for a new installation: every pose feasible, the sigma falls with each.
  sim::CalibSetOptions o;
  const sim::CalibSet set = sim::generateCalibSet(o);
  calib::PosePlanOptions po;
  const auto plan = calib::planPoses(o.mode, set.X_true, set.Y_true, set.K, set.board, 10, {}, po);
  ASSERT_EQ(plan.size(), 10u);
  EXPECT_LT(plan.back().sigma_translation_m.norm(), plan[5].sigma_translation_m.norm());
  EXPECT_THROW(calib::planPoses(o.mode, set.X_true, set.Y_true, set.K, set.board, 2), Error);
}

// Issue 14: a stored calibration predicts fresh views; a drifted one does not.
TEST(HandEyeCheck, DriftedMountIsNoticed) {
  sim::CalibSetOptions o;
  o.n_views = 8;
  o.camera_pose_by_pnp = true, o.pixel_noise_px = 0.3;
  for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
    o.mode = mode;
    o.seed = 41;
    const sim::CalibSet set = sim::generateCalibSet(o);
    // The robot's own 1 mrad / 1 mm leave about 2 px at 0.5 m.
    const auto ok = calib::checkHandEye(set.views, set.K, mode, set.X_true);
    EXPECT_LT(ok.median_rms_px, 3.0);
    EXPECT_LT(ok.median_mm, 2.5);
    const auto ok_stored = calib::checkHandEye(set.views, set.K, mode, set.X_true, &set.Y_true);
    EXPECT_FALSE(ok_stored.board_refit);
    EXPECT_LT(ok_stored.median_rms_px, 3.0);
    // The camera knocked by 2 degrees on its mount: the views disagree even with the board refitted.
    Pose drifted = set.X_true;
    drifted.linear() = drifted.linear() * calib::rotationFromVector({0.035, 0, 0});
    const auto bad = calib::checkHandEye(set.views, set.K, mode, drifted);
    EXPECT_GT(bad.median_rms_px, 2 * ok.median_rms_px) << bad.median_rms_px;
    EXPECT_GT(bad.median_rms_px, 4.0);
  }
  EXPECT_THROW(calib::checkHandEye({}, sim::generateCalibSet(o).K, o.mode, Pose::Identity()), Error);
}

TEST(HandEye, DegenerateSetsAreFlagged) {
  sim::CalibSetOptions o;
  const sim::CalibSet set = sim::generateCalibSet(o);
  // Too few views.
  std::vector<calib::HandEyeView> two(set.views.begin(), set.views.begin() + 2);
  auto r = calib::solveHandEye(two, set.K);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.solved);  // no per-view RMS to report
  EXPECT_NE(r.reason.find("views"), std::string::npos);
  // Pure translations: no rotation between robot poses.
  std::vector<calib::HandEyeView> flat = set.views;
  for (auto& v : flat) v.T_base_gripper.linear() = set.views[0].T_base_gripper.linear();
  r = calib::solveHandEye(flat, set.K);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("degenerate"), std::string::npos) << r.reason;
  // Rotations about one axis only.
  std::vector<calib::HandEyeView> one_axis = set.views;
  for (size_t k = 0; k < one_axis.size(); ++k)
    one_axis[k].T_base_gripper.linear() = Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r = calib::solveHandEye(one_axis, set.K);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("parallel"), std::string::npos) << r.reason;
  // Corner count mismatch is an error naming the view.
  std::vector<calib::HandEyeView> bad = set.views;
  bad[1].corners_px.pop_back();
  try {
    calib::solveHandEye(bad, set.K);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(bad[1].name), std::string::npos);
  }
}

TEST(CalibFiles, PosesCsvErrorsNameTheRow) {
  const std::string dir = test::scratch("calib_io");
  const std::string head = "image,tx,ty,tz,qx,qy,qz,qw\n";
  test::writeBytes(dir + "/ok.csv", head + "a.png,0.1,0.2,0.3,0,0,0,1\nb.png,0.1,0.2,0.4,0,0,0.7071068,0.7071068\n");
  const auto p = io::readPosesCsv(dir + "/ok.csv");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NEAR(p[1].T_base_gripper.translation().z(), 0.4, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(p[1].T_base_gripper.linear()).angle(), M_PI / 2, 1e-6);
  auto msg = [&](const std::string& body) {
    test::writeBytes(dir + "/bad.csv", body);
    try {
      io::readPosesCsv(dir + "/bad.csv");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg(head + "a.png,0,0,0,0,0,0,2\n").find("bad.csv:2"), std::string::npos);  // non-unit quaternion
  EXPECT_NE(msg(head + "a.png,0,0,0,0,0,0,2\n").find("norm"), std::string::npos);
  EXPECT_NE(msg(head + "a.png,0,0,0,0,0,0,1\na.png,1,0,0,0,0,0,1\n").find("twice"), std::string::npos);
  EXPECT_NE(msg(head + "a.png,0,0,0,0,0,0,1\nb.png,0,0,0,0,0,0,1\n").find("duplicates row 2"), std::string::npos);
  EXPECT_NE(msg(head + "a.png,0,0,x,0,0,0,1\n").find("not a number"), std::string::npos);
  EXPECT_NE(msg("name,x\n").find("header"), std::string::npos);
  EXPECT_NE(msg(head).find("no pose rows"), std::string::npos);
}

TEST(CalibFiles, BoardAndResultYamlRoundTrip) {
  const std::string dir = test::scratch("calib_yaml");
  calib::BoardDefinition b{"chessboard", 8, 5, 0.02};
  io::writeBoardYaml(dir + "/board.yaml", b);
  const auto back = io::readBoardYaml(dir + "/board.yaml");
  EXPECT_EQ(back.cols, 8);
  EXPECT_DOUBLE_EQ(back.square_m, 0.02);
  test::writeBytes(dir + "/bad_board.yaml", "%YAML:1.0\n---\ntype: chessboard\ncols: 8\nrows: 8\nsquare_m: 0.02\n");
  EXPECT_THROW(io::readBoardYaml(dir + "/bad_board.yaml"), Error);  // square board: ambiguous
  sim::CalibSetOptions o;
  o.mode = calib::HandEyeMode::eye_to_hand;
  const auto set = sim::generateCalibSet(o);
  calib::HandEyeOptions ho;
  ho.mode = o.mode;
  const auto r = calib::solveHandEye(set.views, set.K, ho);
  ASSERT_TRUE(r.ok);
  io::writeHandEyeYaml(dir + "/he.yaml", r);
  const auto f = io::readHandEyeYaml(dir + "/he.yaml");
  EXPECT_EQ(f.mode, calib::HandEyeMode::eye_to_hand);
  EXPECT_LT((f.T.matrix() - r.X.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  test::writeBytes(dir + "/bad_he.yaml", "%YAML:1.0\n---\nmode: eye_in_hand\n");
  EXPECT_THROW(io::readHandEyeYaml(dir + "/bad_he.yaml"), Error);
}

TEST(Board, CharucoCornersAndPose) {
  sim::CalibSetOptions o;
  o.n_views = 2;
  o.board = {"charuco", 9, 6, 0.03, 0.022, "DICT_4X4_50"};
  const sim::CalibSet set = sim::generateCalibSet(o);
  for (int v = 0; v < 2; ++v) {
    const ColorImage im = sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[v], 2.0, 3 + v);
    const calib::BoardObservation ob = calib::detectBoard(im, set.board, set.K);
    ASSERT_TRUE(ob.found) << ob.reason;
    EXPECT_GE(ob.corners_px.size(), 30u);
    ASSERT_EQ(ob.object_points.size(), ob.corners_px.size());
    EXPECT_LT(calib::translationError(ob.T_camera_board, set.T_camera_board_true[v]), 0.003);
    EXPECT_LT(calib::rotationError(ob.T_camera_board, set.T_camera_board_true[v]), 0.01);
  }
  const std::string dir = test::scratch("charuco");
  io::writeBoardYaml(dir + "/b.yaml", o.board);
  const auto back = io::readBoardYaml(dir + "/b.yaml");
  EXPECT_EQ(back.type, "charuco");
  EXPECT_DOUBLE_EQ(back.marker_m, 0.022);
  calib::BoardDefinition bad = o.board;
  bad.marker_m = 0.04;  // larger than the square
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
}

// Found by fuzz_board_yaml and fuzz_handeye_yaml (fuzz/regressions/): OpenCV threw past our
// error path for a marker larger than its square, and a garbled matrix size asked for 64 GB.
TEST(CalibFiles, HostileYamlGivesErrorsNotCrashes) {
  const std::string dir = test::scratch("calib_hostile");
  using test::errorOf;
  test::writeBytes(dir + "/b.yaml",
                   "%YAML:1.0\n---\ntype: charuco\ncols: 9\nrows: 6\nsquare_m: 0.03\nmarker_m: 5.022\n");
  EXPECT_NE(errorOf([&] { io::readBoardYaml(dir + "/b.yaml"); }).find("marker_m"), std::string::npos);
  test::writeBytes(dir + "/big.yaml", "%YAML:1.0\n---\ntype: chessboard\ncols: 5000\nrows: 6\nsquare_m: 0.03\n");
  EXPECT_NE(errorOf([&] { io::readBoardYaml(dir + "/big.yaml"); }).find("limit"), std::string::npos);
  test::writeBytes(dir + "/he.yaml",
                   "%YAML:1.0\n---\nmode: eye_to_hand\nT_base_camera: !!opencv-matrix\n   rows: 4\n"
                   "   cols: 4000000000\n   dt: d\n   data: [ 1., 0., 0., 0. ]\n");
  EXPECT_NE(errorOf([&] { io::readHandEyeYaml(dir + "/he.yaml"); }).find("4x4"), std::string::npos)
      << errorOf([&] { io::readHandEyeYaml(dir + "/he.yaml"); });
}

// Found by fuzz_board_yaml and fuzz_handeye_yaml (every input in fuzz/regressions/): OpenCV's
// YAML parser loops forever on a NUL byte or a malformed document marker and lets
// std::length_error escape; each is refused with a reason naming the file.
TEST(CalibFiles, YamlParserHazardsAreRefused) {
  namespace fs = std::filesystem;
  int n = 0;
  for (const char* kind : {"handeye_yaml", "board_yaml"})
    for (const auto& e : fs::directory_iterator(pomona::test::sourcePath(std::string("fuzz/regressions/") + kind))) {
      const std::string f = e.path().string();
      try {
        if (std::string(kind) == "board_yaml")
          io::readBoardYaml(f);
        else
          io::readHandEyeYaml(f);
        ADD_FAILURE() << f << " was accepted";
      } catch (const Error& err) {
        EXPECT_NE(std::string(err.what()).find(f), std::string::npos) << err.what();
      }
      ++n;
    }
  EXPECT_GE(n, 6);
}
