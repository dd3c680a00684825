#include "hal/unique_fd.h"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

namespace lenslet::hal {

void UniqueFd::reset(int fd) {
  if (fd_ >= 0 && fd_ != fd) {
    ::close(fd_);  // close() errors on Linux still release the fd; nothing to do
  }
  fd_ = fd;
}

Result<UniqueFd> makeEventFd() {
  const int fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd < 0) {
    return Error::device(std::string("eventfd: ") + std::strerror(errno));
  }
  return UniqueFd(fd);
}

void signalEventFd(int fd) {
  const uint64_t one = 1;
  // Only fails with EAGAIN when the counter would overflow, and then the fd
  // is readable anyway.
  [[maybe_unused]] const ssize_t n = ::write(fd, &one, sizeof one);
}

bool drainEventFd(int fd) {
  uint64_t value = 0;
  return ::read(fd, &value, sizeof value) == static_cast<ssize_t>(sizeof value);
}

bool isReadable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN) != 0;
}

}  // namespace lenslet::hal
