#include "hal/buttons.h"

#include <algorithm>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace lenslet::hal {
namespace {

template <typename T>
T orThrow(Result<T> result, const char* what) {
  if (!result) {
    throw std::runtime_error(std::string(what) + ": " + result.error().message);
  }
  return std::move(result).value();
}

std::vector<std::string> checkedNames(std::vector<std::string> names) {
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (name.empty() || !seen.insert(name).second) {
      throw std::invalid_argument("ButtonInput: button names must be unique and non-empty ('" +
                                  name + "')");
    }
  }
  return names;
}

}  // namespace

const char* toString(ButtonAction action) {
  switch (action) {
    case ButtonAction::Press:
      return "press";
    case ButtonAction::Release:
      return "release";
    case ButtonAction::LongPress:
      return "long-press";
  }
  return "?";
}

ButtonInput::ButtonInput(Clock& clock, std::vector<std::string> names, DebounceConfig debounce)
    : clock_(clock),
      names_(checkedNames(std::move(names))),
      debounce_(debounce),
      ready_fd_(orThrow(makeEventFd(), "buttons")),
      timer_(orThrow(clock.createTimer(), "buttons")),
      group_(orThrow(PollGroup::create(), "buttons")) {
  [[maybe_unused]] const Debouncer check(debounce_);  // throws for a bad config
  orThrow(group_.add(ready_fd_.get()), "buttons");
  orThrow(group_.add(timer_->fd()), "buttons");
}

ButtonInput::~ButtonInput() = default;

Status ButtonInput::start() {
  if (running_) {
    throw std::logic_error("ButtonInput::start: already started");
  }
  debouncers_.assign(names_.size(), Debouncer(debounce_));
  queue_.clear();
  drainEventFd(ready_fd_.get());
  timer_->disarm();
  stats_ = {};
  running_ = true;
  Status status = startDevice();
  if (!status) {
    running_ = false;
  }
  return status;
}

void ButtonInput::stop() {
  if (!running_) {
    return;
  }
  stopDevice();
  running_ = false;
  timer_->disarm();
  queue_.clear();
  drainEventFd(ready_fd_.get());
}

std::optional<ButtonEvent> ButtonInput::take() {
  if (!running_) {
    return std::nullopt;
  }
  timer_->consume();
  raw_.clear();
  readRawEdges(raw_);
  stats_.raw_edges += raw_.size();
  for (const RawEdge& edge : raw_) {
    if (edge.button >= debouncers_.size()) {
      throw std::logic_error("ButtonInput: raw edge for button " + std::to_string(edge.button) +
                             " of " + std::to_string(debouncers_.size()));
    }
    debouncers_[edge.button].edge(edge.timestamp_ns, edge.pressed);
  }

  const int64_t now = clock_.nowNs();
  std::vector<ButtonEvent> decided;
  std::optional<int64_t> next;
  for (size_t i = 0; i < debouncers_.size(); ++i) {
    Debouncer& debouncer = debouncers_[i];
    debouncer.advance(now);
    for (const DebounceEvent& event : debouncer.takeEvents()) {
      decided.push_back(ButtonEvent{names_[i], event.action, event.timestamp_ns});
    }
    if (const std::optional<int64_t> due = debouncer.nextDeadline();
        due && (!next || *due < *next)) {
      next = due;
    }
  }
  std::stable_sort(decided.begin(), decided.end(), [](const ButtonEvent& a, const ButtonEvent& b) {
    return a.timestamp_ns < b.timestamp_ns;
  });
  stats_.events += decided.size();
  for (ButtonEvent& event : decided) {
    if (queue_.size() >= kMaxQueued) {
      queue_.pop_front();
      ++stats_.dropped;
    }
    queue_.push_back(std::move(event));
  }
  if (next) {
    timer_->arm(*next);
  } else {
    timer_->disarm();
  }

  if (queue_.empty()) {
    drainEventFd(ready_fd_.get());
    return std::nullopt;
  }
  ButtonEvent event = std::move(queue_.front());
  queue_.pop_front();
  if (queue_.empty()) {
    drainEventFd(ready_fd_.get());
  } else {
    signalEventFd(ready_fd_.get());
  }
  return event;
}

}  // namespace lenslet::hal
