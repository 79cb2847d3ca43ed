#pragma once
// Organized PCD files (ZED-style XYZRGB / XYZRGBA, metres, NaN where no depth).
// Reading validates the header and the payload size before PCL parses it, so a truncated
// or non-organized file gives a pomona::Error naming the file, never a crash.
#include <string>

#include "pomona/io/input_limits.hpp"
#include "pomona/types.hpp"

namespace pomona::io {

enum class PcdEncoding { ascii, binary, binary_compressed };

// Requires height > 1 (organized) and x, y, z fields (32-bit float); rgb/rgba is optional (black
// if absent). Declared sizes are checked against limits.max_cloud_points before any allocation.
OrganizedCloud readOrganizedPcd(const std::string& path, const InputLimits& limits = {});
// Reads any PCD with x y z (organized or not) into a 1-row cloud when unorganized.
OrganizedCloud readPcd(const std::string& path, const InputLimits& limits = {});
// Whether a PCD is organized (HEIGHT > 1), from its checked header alone (the payload is left
// to the reader); header errors as readPcd's.
bool isOrganizedPcd(const std::string& path, const InputLimits& limits = {});
// sensor (optional): a depth sensor preset name, stored as the header comment "# sensor: NAME".
void writeOrganizedPcd(const std::string& path, const OrganizedCloud& cloud, PcdEncoding encoding = PcdEncoding::binary,
                       const std::string& sensor = "");
// The sensor a PCD's header comment "# sensor: NAME" names (pomona/depth_noise.hpp), "" when
// it names none; an unknown name is an error naming the file and the known presets.
std::string readPcdSensor(const std::string& path);

}  // namespace pomona::io
