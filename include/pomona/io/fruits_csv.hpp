#pragma once
// The fruits CSV of `pomona analyze --csv` (docs/formats.md): one row per fruit of every frame,
// for spreadsheets. Header
//   frame,id,status,x_m,y_m,z_m,diameter_mm,sigma_x_mm,sigma_y_mm,sigma_z_mm,visible_fraction,cluster,pick_rank,error
// Camera-frame centres in metres; empty cells where a fruit has no centre. A frame that failed
// is one row with its error and no fruit.
#include <string>
#include <vector>

#include "pomona/io/json.hpp"

namespace pomona::io {

std::string fruitsCsvString(const std::vector<FrameResult>& frames);
// The same in pieces, for a batch written frame by frame (io::AtomicFileWriter): the header
// line, then each frame's rows.
std::string fruitsCsvHeader();
std::string fruitsCsvRows(const FrameResult& frame);
void writeFruitsCsv(const std::string& path, const std::vector<FrameResult>& frames);  // atomically

}  // namespace pomona::io
