#pragma once
// lensletd's exit codes: sysexits.h values, so that systemd's
// RestartPreventExitStatus= can tell a bad file, which a restart cannot fix,
// from a device that may come back. Chosen from an error's kind, here only.

#include "pipeline/core/result.h"

namespace lenslet::firmware {

constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;
constexpr int kExitDeviceError = 69;    // EX_UNAVAILABLE: restarted
constexpr int kExitInternalError = 70;  // EX_SOFTWARE: restarted
constexpr int kExitIoError = 74;        // EX_IOERR: restarted
constexpr int kExitConfigError = 78;    // EX_CONFIG: not restarted (RestartPreventExitStatus=78)

constexpr int exitCodeFor(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::Configuration:
      return kExitConfigError;
    case ErrorKind::Device:
      return kExitDeviceError;
    case ErrorKind::Io:
      return kExitIoError;
    case ErrorKind::Internal:
      return kExitInternalError;
  }
  return kExitInternalError;
}

}  // namespace lenslet::firmware
