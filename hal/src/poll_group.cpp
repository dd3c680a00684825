#include "hal/poll_group.h"

#include <cerrno>
#include <cstring>
#include <string>

#include <sys/epoll.h>

namespace lenslet::hal {

Result<PollGroup> PollGroup::create() {
  const int fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (fd < 0) {
    return Error::device(std::string("epoll_create1: ") + std::strerror(errno));
  }
  return PollGroup(UniqueFd(fd));
}

Status PollGroup::add(int fd) {
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  if (::epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, fd, &ev) != 0) {
    return Error::device("epoll_ctl(ADD, fd " + std::to_string(fd) + "): " + std::strerror(errno));
  }
  return Ok{};
}

Status PollGroup::remove(int fd) {
  if (::epoll_ctl(epoll_.get(), EPOLL_CTL_DEL, fd, nullptr) != 0) {
    return Error::device("epoll_ctl(DEL, fd " + std::to_string(fd) + "): " + std::strerror(errno));
  }
  return Ok{};
}

}  // namespace lenslet::hal
