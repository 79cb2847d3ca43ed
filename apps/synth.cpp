// pomona synth: write a synthetic orchard scene (frame dir + organized PCD + truth.json).
#include <iostream>

#include "commands.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"
#include "pomona/sim/calib_set.hpp"
#include "pomona/sim/render.hpp"
#include "pomona/io/calib_set_dir.hpp"
#include "pomona/io/scene_dir.hpp"

namespace pomona::app {

namespace {

// pomona synth calib: a hand-eye calibration set (images, poses CSV, board, truth).
void addSynthCalib(CLI::App* parent, Runner& run) {
  struct Args {
    std::string mode = "eye-in-hand", camera = "realsense-d415", out, board = "chessboard";
    int views = 10;
    std::uint64_t seed = 1;
    double robot_rot = 0.001, robot_trans = 0.001, grey_noise = 3.0;
    bool force = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent->add_subcommand("calib", "Render a synthetic hand-eye calibration set with ground truth");
  cmd->add_option("--mode", a->mode, "eye-in-hand or eye-to-hand")->capture_default_str();
  cmd->add_option("--camera", a->camera, "Camera model")->capture_default_str();
  cmd->add_option("--views", a->views, "Number of robot poses / images")->capture_default_str();
  cmd->add_option("--board", a->board,
                  "chessboard (9x6 inner corners, 30 mm) or charuco (same, 22 mm DICT_4X4_50 markers)")
      ->check(CLI::IsMember({"chessboard", "charuco"}))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Random seed")->capture_default_str();
  cmd->add_option("--robot-rotation-noise", a->robot_rot, "Robot pose noise, radians per axis (1 sigma)")
      ->capture_default_str();
  cmd->add_option("--robot-translation-noise", a->robot_trans, "Robot pose noise, metres per axis")
      ->capture_default_str();
  cmd->add_option("--grey-noise", a->grey_noise, "Image noise, grey levels (1 sigma)")->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory (new or empty, unless --force)")->required();
  cmd->add_flag("--force", a->force, "Write into a non-empty --out directory, replacing files of the same names");
  cmd->callback([a, &run] {
    run = [a] {
      if (!(a->grey_noise >= 0 && a->grey_noise <= 100)) throw Error("--grey-noise must be in [0, 100] grey levels");
      sim::CalibSetOptions o;
      o.mode = calib::parseHandEyeMode(a->mode);
      o.camera = a->camera;
      o.n_views = a->views;
      if (a->board == "charuco") o.board = {"charuco", 9, 6, 0.03, 0.022, "DICT_4X4_50"};
      o.seed = a->seed;
      o.robot_rotation_noise_rad = a->robot_rot, o.robot_translation_noise_m = a->robot_trans;
      o.camera_rotation_noise_rad = o.camera_translation_noise_m = 0;  // the images carry the camera's noise
      const sim::CalibSet set = sim::generateCalibSet(o);
      io::writeDirectoryAtomically(a->out, a->force,
                                   [&](const std::string& tmp) { io::writeCalibSetDir(tmp, set, a->grey_noise); });
      std::cout << "wrote " << a->out << ": " << set.views.size() << " views, " << calib::toString(set.mode)
                << ", images/ poses.csv board.yaml intrinsics.yaml truth.yaml\n";
      return 0;
    };
  });
}

}  // namespace

void addSynth(CLI::App& app, Runner& run) {
  struct Args {
    std::uint64_t seed = 1;
    std::string camera = "realsense-d415";
    int apples = 12;
    std::vector<double> distance = {0.5, 1.2};
    double occlusion = 0.5;
    std::string background = "sky";
    std::vector<std::string> artefacts;
    double leaves_per_apple = 3.0, green_wood = 0;
    int branches = 5, wires = 0, posts = 0;
    std::string out;
    bool force = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("synth", "Render a synthetic orchard scene with ground truth");
  cmd->add_option("--seed", a->seed, "Random seed (same seed, same bytes)")->capture_default_str();
  cmd->add_option("--camera", a->camera, "Camera model: realsense-d415, azure-kinect, zed2")->capture_default_str();
  cmd->add_option("--apples", a->apples, "Number of apples")->capture_default_str();
  cmd->add_option("--distance", a->distance, "Apple depth range MIN MAX in metres")->expected(2)->capture_default_str();
  cmd->add_option("--occlusion", a->occlusion, "Maximum leaf cover per apple, 0..0.9")->capture_default_str();
  cmd->add_option("--background", a->background, "sky (ground + sky), hedge, none")->capture_default_str();
  cmd->add_option("--leaves-per-apple", a->leaves_per_apple, "Leaves scattered over the canopy per apple, 0..50")
      ->capture_default_str();
  cmd->add_option("--branches", a->branches, "Branches from the trunk, 0..50")->capture_default_str();
  cmd->add_option("--wires", a->wires, "Trellis wires across the canopy, 0..20")->capture_default_str();
  cmd->add_option("--posts", a->posts, "Posts, 0..10")->capture_default_str();
  cmd->add_option("--green-wood", a->green_wood,
                  "Share of branches, trunk and wires painted leaf-green (moss, coating), 0..1")
      ->capture_default_str();
  std::string art_names = "none";
  for (const auto& n : sim::artefactNames()) art_names += ", " + n;
  cmd->add_option("--artefacts", a->artefacts, "Real-sensor artefacts to render (docs/simulation.md): " + art_names)
      ->delimiter(',');
  cmd->add_option("--out", a->out, "Output directory (required; new or empty, unless --force)");
  cmd->add_flag("--force", a->force, "Write into a non-empty --out directory, replacing files of the same names");
  addSynthCalib(cmd, run);
  cmd->callback([a, cmd, &run] {
    if (cmd->got_subcommand("calib")) return;
    run = [a] {
      if (a->out.empty()) throw Error("synth: --out DIR is required");
      const sim::CameraModel camera = sim::cameraModel(a->camera);
      sim::SceneOptions o;
      o.seed = a->seed;
      o.n_apples = a->apples;
      o.min_distance_m = a->distance[0];
      o.max_distance_m = a->distance[1];
      o.max_occlusion = a->occlusion;
      o.background = sim::parseBackground(a->background);
      o.artefacts = sim::artefactsByNames(a->artefacts);
      o.leaves_per_apple = a->leaves_per_apple;
      o.n_branches = a->branches, o.n_wires = a->wires, o.n_posts = a->posts, o.green_wood_fraction = a->green_wood;
      const sim::Scene scene = sim::generateScene(o, camera);
      const sim::Rendered r = sim::render(scene, camera, a->seed);
      io::writeDirectoryAtomically(a->out, a->force,
                                   [&](const std::string& tmp) { io::writeSceneDir(tmp, scene, camera, r); });
      int visible = 0;
      for (const auto& t : r.truth) visible += t.visible_px > 0;
      std::cout << "wrote " << a->out << ": " << camera.name << " " << camera.intrinsics.width << "x"
                << camera.intrinsics.height << ", " << scene.apples.size() << " apples (" << visible << " visible), "
                << scene.leaves.size() << " leaves, " << scene.branches.size()
                << " rigid (trunk, branches, wires, posts)\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
