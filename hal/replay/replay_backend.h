#pragma once
// Registers the replay family: camera backend "replay" (replay_camera.h,
// settings in [camera.replay]) and its probe. A recording is not a device,
// so the probe lists nothing; `lenslet probe` shows only hardware. Call once
// at start-up before creating backends by name (later calls do nothing).

namespace lenslet::hal::replay {

// Runs on: any thread (thread-safe, idempotent).
void registerReplayBackend();

}  // namespace lenslet::hal::replay
