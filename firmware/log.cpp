#include "firmware/log.h"

namespace lenslet::firmware {

// Named "lensletd" for thresholds (LENSLET_LOG_LEVELS=lensletd:debug); no
// label, as each message starts with the part it is about.
LENSLET_LOG_DEFINE_CATEGORY(Service, "lensletd", "")

}  // namespace lenslet::firmware
