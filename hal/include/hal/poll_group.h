#pragma once
// Several fds behind one pollable fd (an epoll instance, level-triggered).
// A device whose readiness comes from more than one source (a mailbox eventfd
// and a timer, or several GPIO line fds and a debounce timer) exposes the
// group's fd as its eventFd(): it is readable while any member is readable.

#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::hal {

class PollGroup {
 public:
  // Runs on: any thread (start-up).
  static Result<PollGroup> create();

  PollGroup(PollGroup&&) = default;
  PollGroup& operator=(PollGroup&&) = default;

  // Runs on: the owner's thread. The fds stay owned by the caller and must
  // be removed (or outlive the group).
  Status add(int fd);
  Status remove(int fd);

  // Readable while any member is readable.
  int fd() const { return epoll_.get(); }

 private:
  explicit PollGroup(UniqueFd epoll) : epoll_(std::move(epoll)) {}
  UniqueFd epoll_;
};

}  // namespace lenslet::hal
