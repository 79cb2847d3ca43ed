#include "pomona/pipeline_config.hpp"

#include <cmath>

#include "pomona/error.hpp"

namespace pomona {

namespace {

bool fail(std::string* why, const std::string& w) {
  if (why) *why = w;
  return false;
}

bool positive(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

bool RadiusRange::IsValid(std::string* why) const {
  if (!(std::isfinite(min_m) && std::isfinite(max_m) && min_m > 0 && min_m < max_m && max_m < 1))
    return fail(why, "radius: need 0 < min_m < max_m < 1 (metres), got min_m " + std::to_string(min_m) + ", max_m " +
                         std::to_string(max_m));
  return true;
}

void PipelineConfig::setSensor(const std::string& name) {
  depth_noise = sensorPreset(name).noise;
  sensor = name;
}

LocalizeOptions PipelineConfig::localizeOptions(const DepthNoise& noise) const {
  LocalizeOptions o;
  o.lift.max_radius_m = radius.max_m;
  o.fit.min_radius_m = radius.min_m;
  o.fit.max_radius_m = radius.max_m;
  o.fit.depth_noise = noise;
  o.align.enabled = align_boxes;
  o = real_frame_defences ? withRealFrameDefences(o) : withoutRealFrameDefences(o);
  o.fuse_box_radius = real_frame_defences && box_radius;
  o.size_prior.enabled = o.fuse_box_radius && size_prior;
  o.shape.enabled = fruit_spheroid;
  o.fit.flattening_rms = fruit_flattening_rms;
  return o;
}

HarvestOptions PipelineConfig::harvestOptions(const DepthNoise& noise) const {
  HarvestOptions o;
  o.map.resolution_m = map_resolution_m;
  o.map.max_range_m = map_max_range_m;
  o.map.depth_noise = noise;
  o.map.classify_leaves = classify_leaves;
  o.map.threads = threads;
  o.approach.gripper_radius_m = gripper_radius_m;
  o.approach.standoff_m = standoff_m;
  o.approach.leaf_budget_voxels = leaf_budget_voxels;
  o.plan.speed_m_s = arm_speed_m_s;
  return o;
}

bool PipelineConfig::IsValid(std::string* why) const {
  std::string w;
  if (sensor != "custom" && !findSensorPreset(sensor))
    return fail(why, "sensor: '" + sensor + "' is not one of " + sensorPresetNames() + ", custom");
  if (!depth_noise.IsValid(why)) return false;
  if (!radius.IsValid(why)) return false;
  if (!(std::isfinite(fruit_flattening_rms) && fruit_flattening_rms >= 0 && fruit_flattening_rms <= 0.5))
    return fail(why, "fruit_flattening_rms: must be in [0, 0.5] (a fraction of the radius), got " +
                         std::to_string(fruit_flattening_rms));
  if (!detector.IsValid(&w, "detector.")) return fail(why, w);
  if (!(positive(map_resolution_m) && map_resolution_m <= 0.5))
    return fail(why, "map_resolution_m: must be in (0, 0.5] metres");
  if (!(positive(map_max_range_m) && map_max_range_m <= 100))
    return fail(why, "map_max_range_m: must be in (0, 100] metres");
  if (!(positive(gripper_radius_m) && gripper_radius_m < 1))
    return fail(why, "gripper_radius_m: must be in (0, 1) metres");
  if (!(std::isfinite(standoff_m) && standoff_m >= 0 && standoff_m < 2))
    return fail(why, "standoff_m: must be in [0, 2) metres");
  if (leaf_budget_voxels < 0) return fail(why, "leaf_budget_voxels: must be >= 0");
  if (!positive(arm_speed_m_s)) return fail(why, "arm_speed_m_s: must be > 0");
  if (!fusion.IsValid(&w)) return fail(why, "fusion." + w);
  if (threads < 1 || threads > 256) return fail(why, "threads: must be in 1..256");
  // The stage structs check what they add (e.g. the map's own limits).
  if (!localizeOptions().IsValid(&w)) return fail(why, "stage options: " + w);
  if (!harvestOptions().IsValid(&w)) return fail(why, "stage options: " + w);
  return true;
}

}  // namespace pomona
