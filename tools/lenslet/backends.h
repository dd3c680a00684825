#pragma once
// The backend families the tool links, registered once before a command
// creates or probes devices by name.

namespace lenslet::tool {

// The simulated backends and the replay camera. Idempotent.
void registerToolBackends();

}  // namespace lenslet::tool
