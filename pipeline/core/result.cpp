#include "pipeline/core/result.h"

namespace lenslet {

std::string_view errorKindName(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::Configuration:
      return "configuration";
    case ErrorKind::Device:
      return "device";
    case ErrorKind::Io:
      return "I/O";
    case ErrorKind::Internal:
      return "internal";
  }
  return "internal";
}

}  // namespace lenslet
