#pragma once
// Registers every real backend family this build has (KMS, GPIO, the
// cameras), for the programs that drive real hardware (lensletd, lenslet
// record / probe). Safe to call more than once.
//
// Runs on: any thread (start-up).

namespace lenslet::hal {

void registerHardwareBackends();

}  // namespace lenslet::hal
