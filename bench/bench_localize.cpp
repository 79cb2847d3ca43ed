// Localisation benchmark: Pomona's lift + sphere fit against the papers' methods (s000 Hu et
// al., s001 Andriyanov et al.) and PCL's sphere RANSAC, on generated scenes with truth boxes
// as detections, per camera model, distance bin and occlusion bin. Prints markdown.
//
//   bench_localize [--scenes N] [--apples N] [--seed S] [--artefact-scenes N] [--dump] [--no-defences]
//                  [--ablate outline|seeds|no-depth-sides|colour|drifted|inner|rescue|sizes|box-radius|box-sigma|
//                            size-prior|grow|flattening|jackknife]
//                  [--spheroid]
//                  [--artefact NAME[+NAME...]]... [--artefact-range MIN MAX] [--warm-up K]
//
// A second part renders the real-sensor artefacts of issue 12 (sim::Artefacts) one at a time
// and all together, RealSense and Kinect, 0.4-1.2 m (--artefact-range), up to 60 % leaf cover,
// each scene's boxes aligned on its own or from an alignment carried over the row's first K
// scenes (--warm-up, what `analyze` does over a batch), with two Pomona
// rows: the sensor's preset noise model, and the D415 default tightened by the frame's own
// noise estimate (what `analyze` does when the input names no sensor).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/fit/baselines.hpp"
#include "pomona/localize.hpp"
#include "pomona/sim/render.hpp"

using namespace pomona;
using Clock = std::chrono::steady_clock;

namespace {

struct Sample {
  bool ok = false;
  Eigen::Vector3d err = Eigen::Vector3d::Zero();  // estimate - truth, metres
  double diam_err = 0;                            // metres
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();
  double ms = 0;
};

struct Stats {
  std::vector<Sample> s;
  void add(const Sample& x) { s.push_back(x); }
  int n() const { return static_cast<int>(s.size()); }
  int ok() const {
    int k = 0;
    for (const auto& x : s) k += x.ok;
    return k;
  }
  double rmse(int axis) const {
    double a = 0;
    int k = 0;
    for (const auto& x : s)
      if (x.ok) a += x.err[axis] * x.err[axis], ++k;
    return k ? std::sqrt(a / k) : NAN;
  }
  double maxAbs() const {
    double m = 0;
    for (const auto& x : s)
      if (x.ok) m = std::max(m, x.err.cwiseAbs().maxCoeff());
    return m;
  }
  double diamMae() const {
    double a = 0;
    int k = 0;
    for (const auto& x : s)
      if (x.ok) a += std::abs(x.diam_err), ++k;
    return k ? a / k : NAN;
  }
  double failPct() const { return n() ? 100.0 * (n() - ok()) / n() : NAN; }
  double msPer() const {
    double a = 0;
    for (const auto& x : s) a += x.ms;
    return n() ? a / n() : NAN;
  }
  double coverage3() const {  // share of fitted apples with every axis inside 3 sigma
    int in = 0, k = 0;
    for (const auto& x : s) {
      if (!x.ok) continue;
      ++k;
      in += (x.err.cwiseAbs().array() <= 3 * x.sigma.array()).all();
    }
    return k ? 100.0 * in / k : NAN;
  }
  double diamBias() const {
    double a = 0;
    int k = 0;
    for (const auto& x : s)
      if (x.ok) a += x.diam_err, ++k;
    return k ? a / k : NAN;
  }
  double rmse3() const { return std::sqrt((std::pow(rmse(0), 2) + std::pow(rmse(1), 2) + std::pow(rmse(2), 2)) / 3); }
};

const char* kMethods[] = {"pomona", "hu2023 (s000)", "andriyanov2023 (s001)", "pcl-ransac"};
const char* kDist[] = {"0.4-0.8", "0.8-1.2", "1.2-2.0"};
const char* kOcc[] = {"0-30", "30-60", "60-80"};

int distBin(double z) { return z < 0.8 ? 0 : (z < 1.2 ? 1 : (z <= 2.0 ? 2 : -1)); }
int occBin(double occ) { return occ < 0.3 ? 0 : (occ < 0.6 ? 1 : (occ <= 0.8 ? 2 : -1)); }

// Artefact rows: pooled over 0.4-1.2 m and up to 60 % leaf cover. Methods: 0 Pomona with the
// sensor's preset, 1 Pomona with the D415 default tightened by the frame estimate, 2 hu2023,
// 3 andriyanov2023.
bool g_dump = false;                   // --dump: one line per fit on stderr
std::vector<std::string> g_artefacts;  // --artefact: rows for these only
bool g_no_defences = false;            // --no-defences: withoutRealFrameDefences on every Pomona row
std::string g_ablate;                  // --ablate: one of the defences off (diagnosis)
bool g_spheroid = false;               // --spheroid: LocalizeOptions::shape on
int g_warm_up = 0;  // --warm-up K: artefact rows start from the alignment carried over their first K scenes
std::vector<double> g_artefact_range = {0.4, 1.2};  // --artefact-range: the artefact rows' depths, metres

// The Pomona options of every row: the defaults (issue 12's defences on), without them
// (--no-defences), or less one of them (--ablate outline | seeds | no-depth-sides | colour |
// drifted: the colour pass on ok fits only | inner: no refit of drifted fits on the inner half of
// the box's fruit-coloured points | rescue: no colour rescue of failures | sizes: no
// box sizes from the colour image | box-radius: the box's angular size kept out of the radius |
// size-prior: no prior from the frame's other fruit sizes; grow: no fit grown until the checks admit it;
// shrink: no refuted fit shrunk until they admit it);
// --spheroid adds the opt-in spheroid refinement. --ablate flattening: the sigmas allow for no
// flattened fruit (SphereFitOptions::flattening_rms 0; not a defence: with --no-defences too);
// --ablate jackknife: the covariance from the noise model only (SphereFitOptions::
// jackknife_sectors 0; with --no-defences too).
void applyDefenceFlags(LocalizeOptions* lo) {
  if (g_ablate == "flattening") lo->fit.flattening_rms = 0;
  if (g_ablate == "jackknife") lo->fit.jackknife_sectors = 0;
  if (g_no_defences) {
    *lo = withoutRealFrameDefences(*lo);
    return;
  }
  *lo = withRealFrameDefences(*lo);
  if (g_ablate == "outline") lo->visibility.edge_strip_px = 0;
  if (g_ablate == "seeds") lo->silhouette_seeds = false;
  if (g_ablate == "colour") lo->colour.enabled = false;
  if (g_ablate == "drifted") lo->colour.refit_drifted = false;
  if (g_ablate == "rescue") lo->colour.rescue_failures = false;
  if (g_ablate == "grow") lo->grow_to_admit_sigmas = 0;
  if (g_ablate == "shrink") lo->shrink_to_admit_share = 0;
  if (g_ablate == "inner") lo->colour.inner_refit_share = 0;
  if (g_ablate == "sizes") lo->align.sizes_from_colour = false;
  if (g_ablate == "box-radius") lo->fuse_box_radius = false;
  if (g_ablate == "box-sigma") lo->box_sigma_from_colour = false;
  if (g_ablate == "size-prior") lo->size_prior.enabled = false;
  lo->shape.enabled = g_spheroid;
  if (g_ablate == "no-depth-sides") lo->visibility.band_search_px = 0, lo->visibility.no_depth_is_open = false;
}

std::vector<Stats> artefactRow(const std::string& cam_name, const sim::Artefacts& art, int scenes, int apples,
                               std::uint64_t seed) {
  const sim::CameraModel cam = sim::cameraModel(cam_name);
  std::vector<Stats> out(5);
  auto sceneSeed = [&](int k) { return seed + static_cast<std::uint64_t>(k); };
  auto renderScene = [&](int k) {
    sim::SceneOptions so;
    so.seed = sceneSeed(k);
    so.n_apples = apples;
    // Half the scenes in each half of the range.
    const double lo = g_artefact_range[0], hi = g_artefact_range[1], mid = 0.5 * (lo + hi);
    so.min_distance_m = k % 2 ? mid : lo, so.max_distance_m = k % 2 ? hi : mid;
    so.max_occlusion = 0.6;
    so.artefacts = art;
    return sim::render(sim::generateScene(so, cam), cam, so.seed);
  };
  // The frame's detections: every truth box with some visible fruit (the per-frame box
  // alignment learns from all of them); scored: those in range and up to 60 % hidden.
  auto truthBoxes = [](const sim::Rendered& r, std::vector<const sim::AppleTruth*>* scored) {
    std::vector<Detection2D> dets;
    for (const auto& t : r.truth) {
      if (t.visible_px < 20) continue;
      Detection2D det;
      det.box_px = t.box_px;
      det.id = t.id;
      dets.push_back(det);
      const bool in_range = 1 - t.visible_fraction <= 0.6 && t.center_m.z() >= g_artefact_range[0] &&
                            t.center_m.z() <= g_artefact_range[1];
      scored->push_back(in_range ? &t : nullptr);
    }
    return dets;
  };
  auto tightenedFor = [&](const OrganizedCloud& cloud) {
    LocalizeOptions lo;
    lo.fit.depth_noise = cloud::estimateDepthNoise(cloud, sensorPreset(cam_name).noise).noise;
    applyDefenceFlags(&lo);
    return lo;
  };
  // --warm-up K: what `pomona analyze` does over a batch (--align-warmup): the alignment carried
  // frame to frame over the first K scenes, then every scene starts from it.
  BoxAlignment warm;
  for (int k = 0; k < std::min(g_warm_up, 2 * scenes); ++k) {
    const sim::Rendered r = renderScene(k);
    std::vector<const sim::AppleTruth*> ignored;
    LocalizeOptions lo = tightenedFor(*r.frame.cloud);
    lo.box_alignment = warm;
    localizeFruits(*r.frame.cloud, r.frame.intrinsics, truthBoxes(r, &ignored), lo, &warm);
  }
  for (int k = 0; k < 2 * scenes; ++k) {
    const std::uint64_t scene_seed = sceneSeed(k);
    const sim::Rendered r = renderScene(k);
    const OrganizedCloud& cloud = *r.frame.cloud;
    const Intrinsics& K = r.frame.intrinsics;
    LocalizeOptions preset, tightened = tightenedFor(cloud), fallback;
    preset.fit.depth_noise = sensorPreset(cam_name).noise;
    fallback.fit.depth_noise = cloud::estimateDepthNoise(cloud, DepthNoise{}).noise;
    applyDefenceFlags(&preset), applyDefenceFlags(&fallback);
    preset.box_alignment = tightened.box_alignment = fallback.box_alignment = warm;
    std::vector<const sim::AppleTruth*> scored;
    const std::vector<Detection2D> dets = truthBoxes(r, &scored);
    auto record = [&](int m, const sim::AppleTruth& t, bool ok, const Eigen::Vector3d& c, double radius,
                      const Eigen::Vector3d& sigma, double ms) {
      Sample smp;
      smp.ok = ok, smp.ms = ms;
      if (ok) smp.err = c - t.center_m, smp.diam_err = 2 * (radius - t.radius_m), smp.sigma = sigma;
      out[static_cast<size_t>(m)].add(smp);
    };
    int m = 0;
    for (const LocalizeOptions* lo : {&preset, &tightened, &fallback}) {
      const auto t0 = Clock::now();
      const std::vector<Fruit> fruits = localizeFruits(cloud, K, dets, *lo);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() /
                        static_cast<double>(std::max<size_t>(1, dets.size()));
      for (size_t i = 0; i < dets.size(); ++i) {
        if (!scored[i]) continue;
        const sim::AppleTruth& t = *scored[i];
        const Fruit& f = fruits[i];
        record(m, t, f.center_m.has_value(), f.center_m.value_or(Eigen::Vector3d::Zero()), f.radius_m, f.center_sigma_m,
               ms);
        if (g_dump && m == 0) {
          const Eigen::Vector3d e = (f.center_m.value_or(Eigen::Vector3d::Zero()) - t.center_m) * 1e3;
          const Box fit_px = f.center_m ? projectedBox(K, {*f.center_m, f.radius_m}) : Box{};
          const Box true_px = projectedBox(K, {t.center_m, t.radius_m});
          std::fprintf(stderr,
                       "%s seed %llu %s z %.2f occ %.2f r %.1f %s dr %.1f err %.1f %.1f %.1f box %.1f %.1f fit %.1f "
                       "%.1f truth %.1f %.1f var %d sig %.1f %.1f %.1f rd %.1f rb %.1f sb %.1f\n",
                       cam_name.c_str(), static_cast<unsigned long long>(scene_seed), t.id.c_str(), t.center_m.z(),
                       1 - t.visible_fraction, 1e3 * t.radius_m, toString(f.status).c_str(),
                       1e3 * (f.radius_m - t.radius_m), e.x(), e.y(), e.z(), dets[i].box_px.width(),
                       dets[i].box_px.height(), fit_px.width(), fit_px.height(), true_px.width(), true_px.height(),
                       static_cast<int>(t.variety), 1e3 * f.center_sigma_m.x(), 1e3 * f.center_sigma_m.y(),
                       1e3 * f.center_sigma_m.z(), 1e3 * (f.depth_radius_m - t.radius_m),
                       1e3 * (f.box_radius_m - t.radius_m), 1e3 * f.box_radius_sigma_m);
        }
      }
      ++m;
    }
    for (size_t i = 0; i < dets.size(); ++i) {
      if (!scored[i]) continue;
      auto b = fit::baselineHu2023(cloud, K, dets[i].box_px);
      record(3, *scored[i], b.ok, b.center_m, b.radius_m, Eigen::Vector3d::Zero(), 0);
      b = fit::baselineAndriyanov2023(cloud, K, dets[i].box_px);
      record(4, *scored[i], b.ok, b.center_m, b.radius_m, Eigen::Vector3d::Zero(), 0);
    }
  }
  return out;
}

void printArtefactSection(int scenes, int apples, std::uint64_t seed) {
  std::printf(
      "## Real-sensor artefacts (issue 12): %.1f-%.1f m, up to 60 %% leaf cover\n\n"
      "%d scenes x %d apples per camera and artefact, seeds %llu..; truth boxes as drawn on colour, each frame's "
      "boxes through localizeFruits (aligned per frame; ms per box, a second pass included). "
      "pomona = the sensor's preset noise model; pomona (preset + frame estimate) = the preset tightened by the "
      "frame's noise estimate (what Pipeline and pomona analyze do by default); pomona (no sensor) = the D415 "
      "default tightened by the "
      "frame's noise estimate. Diameter bias = mean(estimate - truth); truth diameter is the equatorial one.\n\n"
      "| camera | artefact | method | n | RMSE x | RMSE y | RMSE z | diam MAE | diam bias | fail %% | ms | 3σ cover %% "
      "|\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      g_artefact_range[0], g_artefact_range[1], scenes, apples, static_cast<unsigned long long>(seed));
  const char* names[] = {"pomona", "pomona (preset + frame estimate)", "pomona (no sensor)", "hu2023 (s000)",
                         "andriyanov2023 (s001)"};
  for (const std::string cam : {"realsense-d415", "azure-kinect"}) {
    std::vector<std::string> arts = {"none"};
    for (const auto& n : sim::artefactNames()) arts.push_back(n);
    if (!g_artefacts.empty()) arts = g_artefacts;
    for (const auto& a : arts) {
      // "a+b": several artefacts together (diagnosis of interactions).
      std::vector<std::string> parts;
      for (size_t from = 0;;) {
        const size_t plus = a.find('+', from);
        parts.push_back(a.substr(from, plus == std::string::npos ? std::string::npos : plus - from));
        if (plus == std::string::npos) break;
        from = plus + 1;
      }
      const std::vector<Stats> st = artefactRow(cam, sim::artefactsByNames(parts), scenes, apples, seed);
      for (size_t m = 0; m < st.size(); ++m) {
        const Stats& x = st[m];
        std::printf("| %s | %s | %s | %d | %.1f | %.1f | %.1f | %.1f | %+.1f | %.1f | %.3f | %s |\n", cam.c_str(),
                    a.c_str(), names[m], x.n(), 1e3 * x.rmse(0), 1e3 * x.rmse(1), 1e3 * x.rmse(2), 1e3 * x.diamMae(),
                    1e3 * x.diamBias(), x.failPct(), m < 3 ? x.msPer() : NAN,
                    m < 3 ? std::to_string(static_cast<int>(std::round(x.coverage3()))).c_str() : "-");
      }
    }
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  int scenes = 10, apples = 20, artefact_scenes = 6;
  std::uint64_t seed = 1000;
  bool dump = false, only_artefacts = false;  // dump: one line per Pomona fit on stderr (diagnosis)
  double common_error = fit::SphereFitOptions{}.common_error_fraction;
  CLI::App app{"Localisation benchmark: Pomona against the papers' methods on generated scenes (markdown on stdout)"};
  app.add_option("--scenes", scenes, "Scenes per camera and distance bin")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--apples", apples, "Apples per scene")->check(CLI::Range(1, 200))->capture_default_str();
  app.add_option("--seed", seed, "First scene seed")->capture_default_str();
  app.add_option("--artefact-scenes", artefact_scenes, "Scenes per distance bin in the artefact section (0 = skip it)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_flag("--only-artefacts", only_artefacts, "Print the artefact section only");
  app.add_option("--common-error", common_error, "SphereFitOptions::common_error_fraction")->capture_default_str();
  app.add_flag("--dump", dump, "One line per Pomona fit on stderr");
  app.add_flag("--no-defences", g_no_defences,
               "Every Pomona row without issue 12's real-frame defences (withoutRealFrameDefences: the plain fit)");
  app.add_option(
         "--ablate", g_ablate,
         "One of the defences off (outline, seeds, no-depth-sides, colour, drifted, inner, rescue, sizes, "
         "box-radius, box-sigma, size-prior, grow, shrink), "
         "or flattening: no allowance for flattened fruit in the sigmas, or jackknife: the covariance from the noise "
         "model only")
      ->check(CLI::IsMember({"outline", "seeds", "no-depth-sides", "colour", "drifted", "inner", "rescue", "sizes",
                             "box-radius", "box-sigma", "size-prior", "grow", "shrink", "flattening", "jackknife"}));
  app.add_flag("--spheroid", g_spheroid, "Every Pomona row with the opt-in spheroid refinement (LocalizeOptions::shape)");
  app.add_option("--artefact-range", g_artefact_range,
                 "The artefact rows' depth range MIN MAX, metres (half the scenes in each half; scored in it)")
      ->expected(2)
      ->check(CLI::Range(0.2, 5.0));
  app.add_option("--warm-up", g_warm_up,
                 "Artefact rows: start every scene from the box alignment carried over the first K scenes of the row "
                 "(what pomona analyze --align-warmup does over a batch)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--artefact", g_artefacts,
                 "Artefact rows for these names only (default: none, each, all; a+b = both together)")
      ->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  if (!(g_artefact_range[0] < g_artefact_range[1])) {
    std::fprintf(stderr, "--artefact-range: need MIN < MAX (metres)\n");
    return 2;
  }
  g_dump = dump;
  if (only_artefacts) {
    printArtefactSection(std::max(artefact_scenes, 1), apples, seed);
    return 0;
  }
  std::printf(
      "# Localisation benchmark\n\n%d scenes x %d apples per camera and distance bin, seeds %llu.., "
      "leaf cover up to 80 %%; truth boxes (visible part) as detections.\n\n",
      scenes, apples, static_cast<unsigned long long>(seed));
  // [camera][dist][occ][method]
  std::map<std::string, std::vector<std::vector<std::vector<Stats>>>> all;
  for (const std::string cam_name : {"realsense-d415", "azure-kinect", "zed2"}) {
    const sim::CameraModel cam = sim::cameraModel(cam_name);
    auto& table = all[cam_name];
    table.assign(3, std::vector<std::vector<Stats>>(3, std::vector<Stats>(4)));
    LocalizeOptions lo;
    // The fitter's noise model is the sensor's preset (as `analyze` picks it from the frame).
    lo.fit.depth_noise = sensorPreset(cam_name).noise;
    lo.fit.common_error_fraction = common_error;
    applyDefenceFlags(&lo);
    const double bin_lo[] = {0.4, 0.8, 1.2}, bin_hi[] = {0.8, 1.2, 2.0};
    for (int k = 0; k < 3 * scenes; ++k) {
      sim::SceneOptions so;  // scenes per distance bin, so that every bin is filled alike
      so.seed = seed + static_cast<std::uint64_t>(k);
      so.n_apples = apples;
      so.min_distance_m = bin_lo[k % 3], so.max_distance_m = bin_hi[k % 3];
      so.max_occlusion = 0.8;
      const sim::Scene scene = sim::generateScene(so, cam);
      const sim::Rendered r = sim::render(scene, cam, so.seed);
      const OrganizedCloud& cloud = *r.frame.cloud;
      const Intrinsics& K = r.frame.intrinsics;
      for (const auto& t : r.truth) {
        if (t.visible_px < 20) continue;
        const int db = distBin(t.center_m.z()), ob = occBin(1 - t.visible_fraction);
        if (db < 0 || ob < 0) continue;
        Detection2D det;
        det.box_px = t.box_px;
        det.id = t.id;
        auto& cell = table[static_cast<size_t>(db)][static_cast<size_t>(ob)];
        auto record = [&](int m, bool ok, const Eigen::Vector3d& c, double radius, const Eigen::Vector3d& sigma,
                          double ms) {
          Sample s;
          s.ok = ok;
          s.ms = ms;
          if (ok) s.err = c - t.center_m, s.diam_err = 2 * (radius - t.radius_m), s.sigma = sigma;
          cell[static_cast<size_t>(m)].add(s);
        };
        cloud::FruitPoints pts;
        auto t0 = Clock::now();
        const Fruit f = localizeFruit(cloud, K, det, lo, &pts);
        double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        record(0, f.center_m.has_value(), f.center_m.value_or(Eigen::Vector3d::Zero()), f.radius_m, f.center_sigma_m,
               ms);
        if (dump && !f.center_m)
          std::fprintf(stderr, "%s seed %llu %s z %.2f occ %.2f FAIL %s\n", cam_name.c_str(),
                       static_cast<unsigned long long>(so.seed), t.id.c_str(), t.center_m.z(), 1 - t.visible_fraction,
                       toString(f.status).c_str());
        if (dump && f.center_m) {
          const Eigen::Vector3d e = (*f.center_m - t.center_m) * 1e3, sg = f.center_sigma_m * 1e3;
          std::fprintf(
              stderr, "%s seed %llu %s z %.2f occ %.2f err %.1f %.1f %.1f sig %.2f %.2f %.2f dr %.1f n %d lifted %zu\n",
              cam_name.c_str(), static_cast<unsigned long long>(so.seed), t.id.c_str(), t.center_m.z(),
              1 - t.visible_fraction, e.x(), e.y(), e.z(), sg.x(), sg.y(), sg.z(), 1e3 * (f.radius_m - t.radius_m),
              f.n_points, pts.n_points() + pts.loose.points.size());
        }
        t0 = Clock::now();
        auto b = fit::baselineHu2023(cloud, K, det.box_px);
        ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        record(1, b.ok, b.center_m, b.radius_m, Eigen::Vector3d::Zero(), ms);
        t0 = Clock::now();
        b = fit::baselineAndriyanov2023(cloud, K, det.box_px);
        ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        record(2, b.ok, b.center_m, b.radius_m, Eigen::Vector3d::Zero(), ms);
        t0 = Clock::now();
        // PCL's RANSAC on the same lifted points (every depth window).
        b = !pts.surfaces.empty()
                ? fit::baselinePclRansacSphere(pts.allPoints(), lo.fit.min_radius_m, lo.fit.max_radius_m,
                                               3 * sim::depthSigma(cam, t.center_m.z()) + 0.001)
                : fit::BaselineResult{};
        ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        record(3, b.ok, b.center_m, b.radius_m, Eigen::Vector3d::Zero(), ms);
      }
    }
  }

  std::printf(
      "Errors in mm; time per apple in ms on one core (Pomona: lift + fit; PCL RANSAC: fit on Pomona's lifted "
      "points).\n\n");
  for (const auto& [cam, table] : all) {
    std::printf(
        "## %s\n\n| distance m | leaf cover %% | method | n | RMSE x | RMSE y | RMSE z | max | diam MAE | fail %% | ms "
        "| 3σ cover %% |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        cam.c_str());
    for (int d = 0; d < 3; ++d)
      for (int o = 0; o < 3; ++o)
        for (int m = 0; m < 4; ++m) {
          const Stats& s = table[static_cast<size_t>(d)][static_cast<size_t>(o)][static_cast<size_t>(m)];
          if (s.n() == 0) continue;
          std::printf("| %s | %s | %s | %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f | %.3f | %s |\n", kDist[d],
                      kOcc[o], kMethods[m], s.n(), 1e3 * s.rmse(0), 1e3 * s.rmse(1), 1e3 * s.rmse(2), 1e3 * s.maxAbs(),
                      1e3 * s.diamMae(), s.failPct(), s.msPer(),
                      m == 0 ? std::to_string(static_cast<int>(std::round(s.coverage3()))).c_str() : "-");
        }
    std::printf("\n");
  }
  // Target summary: RealSense, 0.4-1.2 m, up to 60 % leaf cover.
  std::printf(
      "## Target check: realsense-d415, 0.4-1.2 m, up to 60 %% leaf cover\n\n| method | n | RMSE x | RMSE y | RMSE z | "
      "diam MAE | fail %% | ms | 3σ cover %% |\n|---|---|---|---|---|---|---|---|---|\n");
  Stats pooled[4];
  for (int d = 0; d < 2; ++d)
    for (int o = 0; o < 2; ++o)
      for (int m = 0; m < 4; ++m)
        for (const auto& x :
             all["realsense-d415"][static_cast<size_t>(d)][static_cast<size_t>(o)][static_cast<size_t>(m)].s)
          pooled[m].add(x);
  for (int m = 0; m < 4; ++m)
    std::printf("| %s | %d | %.2f | %.2f | %.2f | %.2f | %.1f | %.3f | %s |\n", kMethods[m], pooled[m].n(),
                1e3 * pooled[m].rmse(0), 1e3 * pooled[m].rmse(1), 1e3 * pooled[m].rmse(2), 1e3 * pooled[m].diamMae(),
                pooled[m].failPct(), pooled[m].msPer(),
                m == 0 ? std::to_string(pooled[m].coverage3()).substr(0, 4).c_str() : "-");
  std::printf(
      "\nCentre RMSE (mean over axes) ratio baseline / Pomona: hu2023 %.1fx, andriyanov2023 %.1fx, pcl-ransac "
      "%.1fx\n\n",
      pooled[1].rmse3() / pooled[0].rmse3(), pooled[2].rmse3() / pooled[0].rmse3(),
      pooled[3].rmse3() / pooled[0].rmse3());
  if (artefact_scenes > 0) printArtefactSection(artefact_scenes, apples, seed);
  return 0;
}
