#pragma once
// The backend families the tool links, registered once before a command
// creates or probes devices by name.

namespace lenslet::tool {

// The simulated backends and every hardware family (cameras included, so
// that record and probe see real devices). Idempotent.
void registerToolBackends();

}  // namespace lenslet::tool
