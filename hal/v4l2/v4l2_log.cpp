#include "hal/v4l2/v4l2_log.h"

namespace lenslet::hal::v4l2 {

LENSLET_LOG_DEFINE_CATEGORY(V4l2, "v4l2")

}  // namespace lenslet::hal::v4l2
