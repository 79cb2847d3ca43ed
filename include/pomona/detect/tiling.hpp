#pragma once
// Tiled detection for images larger than the network's field (in the manner of SAHI, Akyon et
// al. 2022): the image is cut into overlapping square tiles, each letterboxed into the network
// at the scale the model was trained at, plus (optionally) one pass over the whole image for
// apples larger than the overlap; all boxes are merged by one NMS across passes. A box from a
// tile that touches the tile's inner edge is dropped: the apple is cut there, and the overlap
// holds it whole in the neighbouring tile (or the whole-image pass has it).
//
// A model that takes any input size (dynamic height and width, like the built-in one) needs no
// tiles for that (nor the letterbox's padding): one pass over the whole image with the network
// input grown to hold it at the tile scale shows every apple at the same size as the tiles
// would, cuts none, and costs the image's pixels once instead of the tiles' overlapping ones
// (768 x 448 network pixels for a 1280 x 720 frame, against 7 passes of 384 x 384: a third of
// the work).
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::detect {

enum class TilingMode {
  off,        // one pass over the letterboxed image (fastest; small apples shrink with the image)
  automatic,  // when the whole image would be shrunk well below the tile scale: one pass with a
              // grown input if the model takes any size (grow_input), else tiles
  always,     // tile every image larger than one tile
};
TilingMode parseTilingMode(const std::string& name);  // "off", "auto", "on"
std::string toString(TilingMode m);

struct TilingOptions {
  TilingMode mode = TilingMode::automatic;
  // Tile side in image pixels. 0 = the network input side (each tile at native resolution,
  // right for a model trained on full frames). The built-in model sets 640: it was trained on
  // 640 x 640 crops letterboxed into its input, so apples keep the size it learned.
  int tile_px = 0;
  // Fraction of a tile shared with each neighbour: an apple up to overlap x tile_px wide lies
  // whole inside some tile.
  double overlap = 0.25;
  // automatic: tile when the whole-image scale falls below this fraction of the tile scale
  // (apples would reach the network at under two thirds of the size a tile gives them).
  double min_scale_ratio = 0.67;
  // Also one pass over the whole image (for apples larger than the overlap).
  bool whole_image = true;
  // Most tiles per image (a 20000 x 20000 frame must not become 1000 forward passes).
  int max_tiles = 64;
  // automatic: for a model that takes any input size, grow the network input to hold the whole
  // image at the tile scale (one pass) instead of tiling, while its longer side stays within
  // max_grown_side (beyond it, tiles: a 4000 x 3000 photo would need a 2400 x 1824 input).
  bool grow_input = true;
  int max_grown_side = 2048;  // network pixels, a multiple of 32 in 32..4096
  // For a model that takes any input size, in every mode: each pass's input is cut to the
  // pass's aspect at the letterbox's scale (rounded up to a multiple of 32) instead of padding it
  // to the configured square: the same scale, fewer pixels (640 x 480 into 384 x 384: 384 x 288).
  bool trim_padding = true;
  bool IsValid(std::string* why) const;
};

// One network pass: the region of the image it sees (pixels), whether it is a tile (its inner
// edges cut apples) or the whole image, and the network input it is letterboxed into (0 x 0 =
// the network's configured input; else a grown or trimmed one, multiples of 32).
struct DetectionPass {
  int x = 0, y = 0, width = 0, height = 0;
  bool is_tile = false;
  int input_w = 0, input_h = 0;
};

// The passes for an image of image_w x image_h into a network of input_w x input_h: one
// whole-image pass when tiling does not apply; in automatic mode, when model_takes_any_size and
// options.grow_input, one whole-image pass with an input grown to the tile scale (if it fits
// max_grown_side); else the tiles (evenly spread, row-major) and then the whole-image pass when
// options.whole_image. With model_takes_any_size and options.trim_padding, each pass's input
// is cut to its aspect (input_w x input_h set where that differs from the configured input).
// Throws pomona::Error on invalid options.
std::vector<DetectionPass> planDetectionPasses(int image_w, int image_h, int input_w, int input_h,
                                               const TilingOptions& options, bool model_takes_any_size = false);

// True when a box found in a tile pass touches an edge of that tile that is not an edge of the
// image (within margin_px), i.e. the apple may continue into the next tile.
bool cutByTileEdge(const Box& box_px, const DetectionPass& pass, int image_w, int image_h, double margin_px);

}  // namespace pomona::detect
