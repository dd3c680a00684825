#pragma once
// The V4L2 backend's log category, "v4l2" (hal/log.h).

#include "hal/log.h"

namespace lenslet::hal::v4l2 {

LENSLET_LOG_DECLARE_CATEGORY(V4l2)

}  // namespace lenslet::hal::v4l2
