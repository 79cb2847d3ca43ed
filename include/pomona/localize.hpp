#pragma once
// Locating apples in one frame: detections + organized cloud -> fitted fruits (camera frame).
// A robot controller usually calls Pipeline (pipeline.hpp), which runs this per frame.
// Stages (each readable on its own): lift (cloud/lift.hpp) -> sphere fit (fit/sphere_fit.hpp).
#include <string>
#include <vector>

#include "pomona/cloud/lift.hpp"
#include "pomona/fit/sphere_fit.hpp"
#include "pomona/types.hpp"

namespace pomona {

struct LocalizeOptions {
  cloud::LiftOptions lift;
  fit::SphereFitOptions fit;
  bool IsValid(std::string* why) const;
};

// One Fruit per detection, in order, ids carried through (or "d<index>" when empty).
// A fruit that cannot be fitted keeps its entry with a status saying why and no centre.
std::vector<Fruit> localizeFruits(const OrganizedCloud& cloud, const Intrinsics& K,
                                  const std::vector<Detection2D>& detections, const LocalizeOptions& options = {});

// A single detection; also returns the lifted points and the fit for inspection.
Fruit localizeFruit(const OrganizedCloud& cloud, const Intrinsics& K, const Detection2D& detection,
                    const LocalizeOptions& options, cloud::FruitPoints* points = nullptr,
                    fit::SphereFitResult* fit = nullptr);

// Share of the fitted sphere's projected disc (inside the image) covered by inlier pixels.
double visibleFraction(const Sphere& sphere, const Intrinsics& K, size_t n_inlier_pixels);

}  // namespace pomona
