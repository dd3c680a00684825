#include "firmware/signal_source.h"

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

namespace lenslet::firmware {
namespace {

sigset_t serviceSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  return set;
}

}  // namespace

SignalSource::SignalSource() {
  const sigset_t set = serviceSignals();
  if (const int r = pthread_sigmask(SIG_BLOCK, &set, nullptr); r != 0) {
    throw std::runtime_error(std::string("cannot block SIGTERM/SIGHUP: ") + std::strerror(r));
  }
  fd_ = hal::UniqueFd(::signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC));
  if (!fd_.isValid()) {
    throw std::runtime_error(std::string("signalfd: ") + std::strerror(errno));
  }
}

SignalSource::~SignalSource() {
  fd_ = hal::UniqueFd();
  const sigset_t set = serviceSignals();
  pthread_sigmask(SIG_UNBLOCK, &set, nullptr);
}

std::optional<ServiceSignal> SignalSource::take() {
  signalfd_siginfo info{};
  for (;;) {
    const ssize_t n = ::read(fd_.get(), &info, sizeof info);
    if (n == static_cast<ssize_t>(sizeof info)) {
      return info.ssi_signo == SIGHUP ? ServiceSignal::Reload : ServiceSignal::Terminate;
    }
    if (n < 0 && errno == EINTR) {
      continue;
    }
    return std::nullopt;
  }
}

}  // namespace lenslet::firmware
