#pragma once
// Detections JSON and results JSON (docs/formats.md). Readers throw pomona::Error naming
// the file and the JSON path of the first field of the wrong shape. Writers refuse non-finite
// numbers and write through a temporary file (io/safe_output.hpp).
#include <string>
#include <vector>

#include "pomona/io/input_limits.hpp"
#include "pomona/io/safe_output.hpp"
#include "pomona/types.hpp"

namespace pomona::io {

// {"detections": [{"box_xyxy_px": [x0,y0,x1,y1], "score": s, "id": "…", "class": "apple"}]}
std::vector<Detection2D> readDetectionsJson(const std::string& path, const InputLimits& limits = {});
void writeDetectionsJson(const std::string& path, const std::vector<Detection2D>& detections);

// Several images' detections: {"images": [{"file": "a.jpg", "detections": [...]}]}.
struct ImageDetections {
  std::string file;
  std::vector<Detection2D> detections;
};
void writeDetectionsJson(const std::string& path, const std::vector<ImageDetections>& images);

struct Cluster {
  int id = 0;
  std::vector<std::string> fruit_ids;
};

struct FrameResult {
  std::string source;
  std::string error;  // why this input gave no result (a batch goes on past it); "" = analysed
  Intrinsics camera;
  std::vector<Fruit> fruits;
  std::vector<Cluster> clusters;
  std::vector<std::string> pick_order;
  std::string annotated_png;  // the annotated image written for this frame (analyze --images); "" = none
};

// One frame's results: fruits as located and planned, clusters as fruit ids per cluster id
// (HarvestPlan::clusters), the picking order as indices into fruits (HarvestPlan::plan.order).
// Throws pomona::Error on an index outside fruits.
FrameResult frameResult(const std::string& source, const Intrinsics& camera, std::vector<Fruit> fruits,
                        const std::vector<std::vector<std::string>>& clusters, const std::vector<int>& pick_order);

// Which part of a sharded batch a results file holds (`analyze --shard K/N`); index 0 = the whole
// batch. inputs_total is the size of the whole sorted input list, so a merge can tell a missing
// shard from an empty one.
struct ShardInfo {
  int index = 0;
  int count = 0;
  size_t inputs_total = 0;
};

// {"frames": [{"source", "camera", "fruits", "clusters", "pick_order"[, "annotated_png"]}]}; a
// frame with an error is {"source", "error"} alone. A shard's file also has
// "shard": {"index", "count", "inputs_total"}.
void writeResultsJson(const std::string& path, const std::vector<FrameResult>& frames, const ShardInfo& shard = {});
std::string resultsJsonString(const std::vector<FrameResult>& frames, const ShardInfo& shard = {});
std::vector<FrameResult> readResultsJson(const std::string& path);

// A results JSON written one frame at a time, so that a batch of any size needs memory for
// one frame only: the same bytes writeResultsJson(path, all_frames, shard) writes, through a
// temporary that finish() renames over path (destroyed unfinished, path keeps its old file).
class ResultsJsonWriter {
 public:
  explicit ResultsJsonWriter(const std::string& path);
  void add(const FrameResult& frame);  // throws pomona::Error on a non-finite number, naming its path
  void finish(const ShardInfo& shard = {});

 private:
  AtomicFileWriter file_;
  std::string path_;
  size_t n_ = 0;
};

struct ResultsFile {
  std::vector<FrameResult> frames;
  ShardInfo shard;
};
ResultsFile readResultsFile(const std::string& path);

}  // namespace pomona::io
