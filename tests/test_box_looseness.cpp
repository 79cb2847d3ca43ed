// cloud/box_looseness: how much larger than their fruit a frame's boxes are, from colour alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>

#include "pomona/cloud/box_looseness.hpp"
#include "scene_util.hpp"

using namespace pomona;

namespace {

using Bgr = std::array<std::uint8_t, 3>;
const Bgr kRed{38, 36, 168}, kLeaf{55, 125, 70};

struct Disc {
  double cx, cy, r;
};

// A 480x360 cloud of leaves with red fruit (discs shaded darker towards the bottom, their
// outline pixel mixed half and half with the leaves behind), 2 grey levels of noise.
// covered(x, y): where a leaf lies in front of a fruit.
OrganizedCloud orchard(
    const std::vector<Disc>& discs, const Bgr& fruit_colour,
    const std::function<bool(int, int)>& covered = [](int, int) { return false; }) {
  return test::paintedCloud(
      480, 360,
      [&](int x, int y) {
        std::array<double, 3> v{double(kLeaf[0]), double(kLeaf[1]), double(kLeaf[2])};
        for (const Disc& d : discs) {
          const double rho = std::hypot(x + 0.5 - d.cx, y + 0.5 - d.cy);
          if (rho > d.r + 0.5 || covered(x, y)) continue;
          const double shade = 1.0 - 0.4 * (y + 0.5 - (d.cy - d.r)) / (2 * d.r);
          const double a = rho > d.r - 0.5 ? 0.5 : 1.0;  // the outline pixel: half fruit, half leaf
          for (int k = 0; k < 3; ++k) v[k] = a * fruit_colour[k] * shade + (1 - a) * kLeaf[k];
        }
        return v;
      },
      11);
}

std::vector<Disc> grid() {
  std::vector<Disc> d;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) d.push_back({60.0 + 120 * i, 60.0 + 120 * j, 40.0 + 3 * ((i + j) % 3)});
  return d;
}

// A reading of boxes grown by g about their fruit: at most the truth, and short of it by no more
// than a pixel a side (the outline's pixel, half fruit, half leaf).
void expectLoosenessOf(double got, double g, const std::vector<Disc>& discs, const char* axis) {
  double r_min = 1e9, r_max = 0;
  for (const Disc& d : discs) r_min = std::min(r_min, d.r), r_max = std::max(r_max, d.r);
  const double truth = 1 + g, box = 2 * r_max * truth;
  EXPECT_LE(got, truth + 0.005) << axis;
  EXPECT_GE(got, box / (box - 2 * (g * r_min - 1)) - 0.01) << axis;  // a pixel a side short, at most
}

// Each disc's box, grown by gx and gy of its size about its centre.
std::vector<Box> boxes(const std::vector<Disc>& discs, double gx, double gy) {
  std::vector<Box> b;
  for (const Disc& d : discs)
    b.push_back({d.cx - d.r * (1 + gx), d.cy - d.r * (1 + gy), d.cx + d.r * (1 + gx), d.cy + d.r * (1 + gy)});
  return b;
}

}  // namespace

TEST(BoxLooseness, ReadsHowLooseTheBoxesAreAndNothingWhereTheyFit) {
  const std::vector<Disc> discs = grid();
  const OrganizedCloud c = orchard(discs, kRed);
  const cloud::FruitColourOptions colour;
  const BoxAlignmentOptions align;
  // Boxes 6 % wider and 12 % taller than the fruit (issue 12's annotated boxes).
  const cloud::BoxLooseness loose = cloud::estimateBoxLooseness(c, boxes(discs, 0.06, 0.12), colour, align);
  EXPECT_EQ(loose.n_boxes, 12);
  expectLoosenessOf(loose.width_ratio, 0.06, discs, "width");
  expectLoosenessOf(loose.height_ratio, 0.12, discs, "height");
  // Boxes that fit the fruit: nothing to shrink.
  const cloud::BoxLooseness exact = cloud::estimateBoxLooseness(c, boxes(discs, 0, 0), colour, align);
  EXPECT_EQ(exact.width_ratio, 1.0);
  EXPECT_EQ(exact.height_ratio, 1.0);
  // Boxes tighter than the fruit are never grown.
  const cloud::BoxLooseness tight = cloud::estimateBoxLooseness(c, boxes(discs, -0.1, -0.1), colour, align);
  EXPECT_EQ(tight.width_ratio, 1.0);
  EXPECT_EQ(tight.height_ratio, 1.0);
  // How well one box reads its fruit's size (BoxLooseness::*_reading_sigma, a fraction of it):
  // boxes on the outline, or loose by a ratio the frame reads and applies, to a few percent (the
  // outline's mixed pixel is about 1 px of 80-92).
  for (const cloud::BoxLooseness* l : {&exact, &loose}) {
    EXPECT_GT(l->width_reading_sigma, 0);
    EXPECT_LT(l->width_reading_sigma, 0.03);
    EXPECT_GT(l->height_reading_sigma, 0);
    EXPECT_LT(l->height_reading_sigma, 0.03);
  }
  // Boxes a tenth smaller than their fruit, never grown: each reads it a tenth short, and the
  // sigma says so.
  EXPECT_GT(tight.width_reading_sigma, 0.08);
  EXPECT_GT(tight.height_reading_sigma, 0.08);
}

TEST(BoxLooseness, JitteredBoxesReadTheirFruitsSizeWorse) {
  // Each edge moved by up to 6 px (uniform: sd 3.5 px, a width's 4.9 px, about 6 % of 85 px):
  // one box then reads its fruit's size about that much worse than boxes on the outline do.
  const std::vector<Disc> discs = grid();
  const OrganizedCloud c = orchard(discs, kRed);
  std::vector<Box> jittered = boxes(discs, 0.06, 0.12);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-6, 6);
  for (Box& b : jittered) b.x0 += u(rng), b.x1 += u(rng), b.y0 += u(rng), b.y1 += u(rng);
  const cloud::BoxLooseness rough =
      cloud::estimateBoxLooseness(c, jittered, cloud::FruitColourOptions{}, BoxAlignmentOptions{});
  ASSERT_GE(rough.n_boxes, 8);
  EXPECT_GT(rough.width_reading_sigma, 0.03);
  EXPECT_LT(rough.width_reading_sigma, 0.2);
  EXPECT_GT(rough.height_reading_sigma, 0.03);
  EXPECT_LT(rough.height_reading_sigma, 0.2);
}

TEST(BoxLooseness, ALeafOverOneSideOfSomeFruitDoesNotMakeTheBoxesLookLooser) {
  // A third of the fruit have a leaf over their left third, and one over their bottom: the
  // smaller gap on each axis and the median over boxes keep the frame's reading.
  const std::vector<Disc> discs = grid();
  auto covered = [&](int x, int y) {
    for (size_t k = 0; k < discs.size(); k += 3) {
      const Disc& d = discs[k];
      if (std::hypot(x - d.cx, y - d.cy) <= d.r + 1 && (x < d.cx - d.r / 3 || y > d.cy + 0.6 * d.r)) return true;
    }
    return false;
  };
  const OrganizedCloud c = orchard(discs, kRed, covered);
  const cloud::BoxLooseness loose =
      cloud::estimateBoxLooseness(c, boxes(discs, 0.06, 0.12), cloud::FruitColourOptions{}, BoxAlignmentOptions{});
  EXPECT_GE(loose.n_boxes, 8);
  expectLoosenessOf(loose.width_ratio, 0.06, discs, "width");
  expectLoosenessOf(loose.height_ratio, 0.12, discs, "height");
}

TEST(BoxLooseness, NoEstimateWithoutColourContrastColourOrEnoughBoxes) {
  const std::vector<Disc> discs = grid();
  const cloud::FruitColourOptions colour;
  const BoxAlignmentOptions align;
  // A green fruit among green leaves: its colour is the surround's.
  const Bgr green{70, 160, 90};
  const cloud::BoxLooseness same =
      cloud::estimateBoxLooseness(orchard(discs, green), boxes(discs, 0.06, 0.12), colour, align);
  EXPECT_EQ(same.n_boxes, 0);
  EXPECT_EQ(same.width_ratio, 1.0);
  EXPECT_EQ(same.height_ratio, 1.0);
  // No colour at all.
  OrganizedCloud grey = orchard(discs, kRed);
  grey.bgr.clear();
  EXPECT_EQ(cloud::estimateBoxLooseness(grey, boxes(discs, 0.06, 0.12), colour, align).n_boxes, 0);
  // Fewer boxes than min_fits, boxes cut by the image border, tiny, empty or absurd boxes.
  const OrganizedCloud c = orchard(discs, kRed);
  const std::vector<Box> all = boxes(discs, 0.06, 0.12);
  const std::vector<Box> few(all.begin(), all.begin() + 3);
  const cloud::BoxLooseness none = cloud::estimateBoxLooseness(c, few, colour, align);
  EXPECT_EQ(none.n_boxes, 0);
  EXPECT_EQ(none.width_reading_sigma, 0);  // no estimate: no reading sigma (the edge model stays)
  EXPECT_EQ(none.height_reading_sigma, 0);
  const std::vector<Box> bad{{-20, -20, 40, 40},   {100, 100, 105, 105}, {0, 0, 0, 0},
                             {300, 200, 250, 150}, {1e9, 1e9, 2e9, 2e9}, {std::nan(""), 0, 10, 10}};
  EXPECT_EQ(cloud::estimateBoxLooseness(c, bad, colour, align).n_boxes, 0);
  EXPECT_EQ(cloud::estimateBoxLooseness(OrganizedCloud{}, boxes(discs, 0.06, 0.12), colour, align).n_boxes, 0);
}
