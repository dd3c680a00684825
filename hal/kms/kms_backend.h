#pragma once
// Registration of the KMS display family (see kms_display.h for its settings).

namespace lenslet::hal::kms {

// Registers display backend "kms" over the real /dev/dri cards. Idempotent.
// Runs on: any thread (start-up).
void registerKmsBackend();

}  // namespace lenslet::hal::kms
