// pomona synth: write a synthetic orchard scene (frame dir + organized PCD + truth.json).
#include <iostream>

#include "commands.hpp"
#include "pomona/error.hpp"
#include "pomona/sim/render.hpp"

namespace pomona::app {

void addSynth(CLI::App& app, Runner& run) {
  struct Args {
    std::uint64_t seed = 1;
    std::string camera = "realsense-d415";
    int apples = 12;
    std::vector<double> distance = {0.5, 1.2};
    double occlusion = 0.5;
    std::string background = "sky";
    std::string out;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("synth", "Render a synthetic orchard scene with ground truth");
  cmd->add_option("--seed", a->seed, "Random seed (same seed, same bytes)")->capture_default_str();
  cmd->add_option("--camera", a->camera, "Camera model: realsense-d415, azure-kinect, zed2")->capture_default_str();
  cmd->add_option("--apples", a->apples, "Number of apples")->capture_default_str();
  cmd->add_option("--distance", a->distance, "Apple depth range MIN MAX in metres")->expected(2)->capture_default_str();
  cmd->add_option("--occlusion", a->occlusion, "Maximum leaf cover per apple, 0..0.9")->capture_default_str();
  cmd->add_option("--background", a->background, "sky (ground + sky), hedge, none")->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a, &run] {
    run = [a] {
      const sim::CameraModel camera = sim::cameraModel(a->camera);
      sim::SceneOptions o;
      o.seed = a->seed;
      o.n_apples = a->apples;
      o.min_distance_m = a->distance[0];
      o.max_distance_m = a->distance[1];
      o.max_occlusion = a->occlusion;
      o.background = sim::parseBackground(a->background);
      const sim::Scene scene = sim::generateScene(o, camera);
      const sim::Rendered r = sim::render(scene, camera, a->seed);
      sim::writeSceneDir(a->out, scene, camera, r);
      int visible = 0;
      for (const auto& t : r.truth) visible += t.visible_px > 0;
      std::cout << "wrote " << a->out << ": " << camera.name << " " << camera.intrinsics.width << "x"
                << camera.intrinsics.height << ", " << scene.apples.size() << " apples (" << visible << " visible), "
                << scene.leaves.size() << " leaves, " << scene.branches.size() << " trunk/branches\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
