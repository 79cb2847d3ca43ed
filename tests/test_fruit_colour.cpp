// cloud/fruit_colour: which of a box's points are of another colour than its fruit.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>

#include "pomona/cloud/fruit_colour.hpp"
#include "scene_util.hpp"

using namespace pomona;

namespace {

using Bgr = std::array<std::uint8_t, 3>;

// A 160x120 cloud (depth 1 m everywhere) painted by `paint`, with 2 grey levels of noise.
OrganizedCloud painted(const std::function<Bgr(int, int)>& paint) {
  return test::paintedCloud(
      160, 120,
      [&](int x, int y) {
        const Bgr b = paint(x, y);
        return std::array<double, 3>{double(b[0]), double(b[1]), double(b[2])};
      },
      7);
}

Bgr scaled(const Bgr& b, double s) {
  return {static_cast<std::uint8_t>(b[0] * s), static_cast<std::uint8_t>(b[1] * s), static_cast<std::uint8_t>(b[2] * s)};
}

const Bgr kRed{38, 36, 168}, kLeaf{55, 125, 70}, kYellow{62, 170, 185};
const Box kBox{50, 30, 110, 90};  // a 60 px box about (80, 60)
constexpr double kR = 28;         // the fruit's image radius: the box is a little loose

double rho(int x, int y) { return std::hypot(x - 80.0, y - 60.0) / kR; }
bool leafAtRim(int x, int y) { return x >= 98 && rho(x, y) > 0.95 && rho(x, y) < 1.5; }  // against its right side

// Every pixel of the box, and the fruit's among them (the "inliers").
void boxPixels(const OrganizedCloud& c, std::vector<Eigen::Vector2i>* px, std::vector<int>* fruit,
               const std::function<bool(int, int)>& is_fruit) {
  for (int y = static_cast<int>(kBox.y0); y < kBox.y1; ++y)
    for (int x = static_cast<int>(kBox.x0); x < kBox.x1; ++x) {
      if (is_fruit(x, y)) fruit->push_back(static_cast<int>(px->size()));
      px->emplace_back(x, y);
    }
  (void)c;
}

}  // namespace

TEST(FruitColour, SetsAsideTheLeafAgainstTheRimAndKeepsTheFruitsShadingAndHighlight) {
  // A red fruit, shaded towards its left edge, a white highlight and a clipped pixel on it, and
  // a leaf pressed against its right side reaching into the box.
  const OrganizedCloud c = painted([](int x, int y) -> Bgr {
    if (leafAtRim(x, y)) return kLeaf;
    const double r = rho(x, y);
    if (r <= 1) {
      if (std::hypot(x - 72.0, y - 52.0) < 3) return {200, 200, 255};  // highlight: red mixed with white
      if (x == 80 && y == 70) return {255, 255, 255};                 // clipped
      return scaled(kRed, 0.45 + 0.55 * (x - 52.0) / 56.0);           // darker to the left
    }
    return y < 40 ? Bgr{240, 205, 165} : kLeaf;  // sky above, canopy around
  });
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [](int x, int y) { return rho(x, y) <= 1; });
  const cloud::FruitColourOptions o;
  const cloud::ChromaModel surround = cloud::surroundColour(c, kBox, Eigen::Vector2d::Zero(), o);
  ASSERT_GT(surround.n, o.min_samples);
  const cloud::FruitColour colour(c, kBox, Eigen::Vector2d::Zero(), px, fruit, o);
  ASSERT_TRUE(colour.valid()) << colour.reason();
  const cloud::FruitColourSplit split = colour.split(px);
  ASSERT_TRUE(split.applied) << split.reason;
  int leaf = 0, leaf_out = 0, fruit_out = 0;
  for (size_t k = 0; k < px.size(); ++k) {
    const int x = px[k].x(), y = px[k].y();
    if (leafAtRim(x, y)) {
      ++leaf;
      leaf_out += !split.keep[k];
    } else if (rho(x, y) <= 1) {
      fruit_out += !split.keep[k];
    }
  }
  ASSERT_GT(leaf, 30);
  EXPECT_GE(leaf_out, leaf * 9 / 10);  // the leaf's points go
  EXPECT_EQ(fruit_out, 0);             // none of the fruit's, dark edge, highlight and clipped pixel included
  EXPECT_EQ(split.removed, static_cast<int>(std::count(split.keep.begin(), split.keep.end(), 0)));
}

TEST(FruitColour, AGreenFruitAmongGreenLeavesKeepsItsPoints) {
  // A fruit of the leaves' own chromaticity (only brighter) cannot be told from them by colour:
  // nothing is set aside.
  const Bgr green = scaled(kLeaf, 1.3);
  const OrganizedCloud c = painted([&](int x, int y) { return rho(x, y) <= 1 ? green : kLeaf; });
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [](int x, int y) { return rho(x, y) <= 1; });
  const cloud::FruitColourOptions o;
  const cloud::FruitColour colour(c, kBox, Eigen::Vector2d::Zero(), px, fruit, o);
  ASSERT_TRUE(colour.valid());
  EXPECT_EQ(colour.split(px).removed, 0);
}

TEST(FruitColour, ABicolouredFruitKeepsItsBlushWhereTheModelSawItsGroundColour) {
  // The fruit's model comes from its yellow side (the blush lies outside the model's ellipse);
  // the red blush is no colour of the green surround either, so it stays.
  const OrganizedCloud c = painted([](int x, int y) -> Bgr {
    if (rho(x, y) > 1) return kLeaf;
    return x > 95 ? kRed : kYellow;
  });
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [](int x, int y) { return rho(x, y) <= 1 && x <= 95; });
  const cloud::FruitColourOptions o;
  const cloud::FruitColour colour(c, kBox, Eigen::Vector2d::Zero(), px, fruit, o);
  ASSERT_TRUE(colour.valid());
  for (size_t k = 0; k < px.size(); ++k) {
    if (rho(px[k].x(), px[k].y()) <= 1) {
      EXPECT_FALSE(colour.otherColour(px[k])) << px[k].transpose();
    }
  }
}

TEST(FruitColour, UnlikeTheSurroundFindsAFruitHalfHiddenByALeafWithoutAFit) {
  // A leaf covers the box centre and the fruit's left half: a model from the centre would be
  // the leaf's. What the surround (canopy) does not hold is the fruit's visible half, shaded
  // side and all; nothing of the leaf. A green fruit among green leaves gives nothing, as does a
  // cloud without colour.
  auto leaf_over = [](int x, int y) { return x < 84 && rho(x, y) <= 1.2; };
  const OrganizedCloud c = painted([&](int x, int y) -> Bgr {
    if (leaf_over(x, y)) return kLeaf;
    if (rho(x, y) <= 1) return scaled(kRed, 0.5 + 0.5 * (y - 32.0) / 56.0);
    return kLeaf;
  });
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [&](int x, int y) { return rho(x, y) <= 1 && !leaf_over(x, y); });
  const cloud::FruitColourOptions o;
  const std::vector<int> unlike = cloud::unlikeSurround(c, kBox, Eigen::Vector2d::Zero(), px, o);
  ASSERT_GT(fruit.size(), 300u);
  EXPECT_GE(unlike.size(), fruit.size() * 95 / 100);
  for (int k : unlike) EXPECT_TRUE(std::binary_search(fruit.begin(), fruit.end(), k)) << px[k].transpose();

  const Bgr green = scaled(kLeaf, 1.3);
  const OrganizedCloud g = painted([&](int x, int y) { return rho(x, y) <= 1 ? green : kLeaf; });
  EXPECT_TRUE(cloud::unlikeSurround(g, kBox, Eigen::Vector2d::Zero(), px, o).empty());
  OrganizedCloud grey = c;
  grey.bgr.clear();
  EXPECT_TRUE(cloud::unlikeSurround(grey, kBox, Eigen::Vector2d::Zero(), px, o).empty());
}

TEST(FruitColour, TheColourIsReadWhereTheAlignmentSaysTheDepthPixelLies) {
  // Colour content 6 px above the depth (a misregistered camera): with the offset given, the
  // leaf's colour is found at its depth pixels and the fruit's at the fruit's.
  const Eigen::Vector2d offset(0, 6);  // depth pixel - colour pixel
  const OrganizedCloud c = painted([](int x, int y) { return leafAtRim(x, y + 6) ? kLeaf : (rho(x, y + 6) <= 1 ? kRed : kLeaf); });
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [](int x, int y) { return rho(x, y) <= 1; });
  const cloud::FruitColourOptions o;
  const cloud::FruitColour aligned(c, kBox, offset, px, fruit, o);
  ASSERT_TRUE(aligned.valid());
  int fruit_out = 0, leaf_out = 0;
  for (const auto& p : px) {
    if (leafAtRim(p.x(), p.y()))
      leaf_out += aligned.otherColour(p);
    else if (rho(p.x(), p.y()) <= 1)
      fruit_out += aligned.otherColour(p);
  }
  EXPECT_EQ(fruit_out, 0);
  EXPECT_GT(leaf_out, 30);
  // Read as if registered, the fruit's lower rim takes the canopy's colour from below it.
  const cloud::FruitColour misread(c, kBox, Eigen::Vector2d::Zero(), px, fruit, o);
  int misread_fruit = 0;
  for (const auto& p : px)
    if (!leafAtRim(p.x(), p.y()) && rho(p.x(), p.y()) <= 1) misread_fruit += misread.otherColour(p);
  EXPECT_GT(misread_fruit, 20);
}

TEST(FruitColour, NothingIsSetAsideWithoutColourOrSamples) {
  OrganizedCloud grey = painted([](int, int) { return Bgr{100, 100, 100}; });
  grey.bgr.clear();  // a cloud without colour (a PCD with xyz only)
  std::vector<Eigen::Vector2i> px{{80, 60}};
  const cloud::FruitColourOptions o;
  const cloud::FruitColour none(grey, kBox, Eigen::Vector2d::Zero(), px, {0}, o);
  EXPECT_FALSE(none.valid());
  EXPECT_NE(none.reason().find("no colour"), std::string::npos) << none.reason();
  EXPECT_FALSE(none.otherColour({80, 60}));
  EXPECT_FALSE(none.split(px).applied);
  EXPECT_EQ(cloud::surroundColour(grey, kBox, Eigen::Vector2d::Zero(), o).n, 0);
  // Too few fruit points to model its colour.
  const OrganizedCloud c = painted([](int x, int y) { return rho(x, y) <= 1 ? kRed : kLeaf; });
  const cloud::FruitColour few(c, kBox, Eigen::Vector2d::Zero(), px, {0}, o);
  EXPECT_FALSE(few.valid());
  EXPECT_NE(few.reason().find("too few"), std::string::npos) << few.reason();
}

TEST(FruitColour, OptionsNameTheBadField) {
  cloud::FruitColourOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.ring_outer = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("ring_outer"), std::string::npos) << why;
  o = {};
  o.colour_noise_levels = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("colour_noise_levels"), std::string::npos) << why;
  o = {};
  o.outlier_chi2 = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("outlier_chi2"), std::string::npos) << why;
}

TEST(FruitColour, FlatNoiselessColoursAndAbsurdOffsetsAreSafe) {
  // A rendered image without noise: every fruit pixel the same colour (a model of zero spread).
  OrganizedCloud c = painted([](int x, int y) { return leafAtRim(x, y) ? kLeaf : (rho(x, y) <= 1 ? kRed : kLeaf); });
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) c.bgr[c.index(x, y)] = leafAtRim(x, y) ? kLeaf : (rho(x, y) <= 1 ? kRed : kLeaf);
  std::vector<Eigen::Vector2i> px;
  std::vector<int> fruit;
  boxPixels(c, &px, &fruit, [](int x, int y) { return rho(x, y) <= 1 && !leafAtRim(x, y); });
  const cloud::FruitColourOptions o;
  const cloud::FruitColour flat(c, kBox, Eigen::Vector2d::Zero(), px, fruit, o);
  ASSERT_TRUE(flat.valid()) << flat.reason();
  EXPECT_FALSE(flat.otherColour({80, 60}));  // the fruit
  EXPECT_TRUE(flat.otherColour({108, 60}));  // the leaf at its right rim
  // An offset past any image reads no colour: no models, nothing set aside.
  const Eigen::Vector2d far(1e30, -1e30);
  const cloud::ChromaModel none = cloud::surroundColour(c, kBox, far, o);
  EXPECT_EQ(none.n, 0);
  const cloud::FruitColour off(c, kBox, far, px, fruit, o);
  EXPECT_FALSE(off.valid());
  EXPECT_FALSE(off.otherColour({108, 60}));
}
