#pragma once
// Debounce and long-press detection for one button, as a pure state machine
// driven by timestamps: no clock, no fds, no threads. Every button backend
// feeds it (through ButtonInput, see buttons.h), so the rules below hold for
// GPIO and simulated buttons alike.
//
// Rules ("settle, then decide"):
//  - Raw edges come in bursts (contact bounce). A burst starts at the first
//    edge after a quiet period and ends once the raw level has not changed
//    for settle_ns. Only then is it judged: if the level it settled at
//    differs from the debounced state, the state changes and one Press or
//    Release is emitted, stamped with the time of the burst's FIRST edge
//    (when the contact actually moved). Otherwise it was a glitch: nothing.
//    So a bounce within the settle time never counts as two presses, and a
//    press or release is reported settle_ns after the bouncing stops.
//  - LongPress: emitted once per press, stamped press time + long_press_ns,
//    if the button is still held then (a release burst that starts at or
//    after that time does not cancel it). If a burst is under way at that
//    moment, the decision waits for the burst to settle: a release stamped
//    before the threshold cancels it, a glitch does not.
//  - Events therefore come out in timestamp order for one button:
//    Press [LongPress] Release.
//  - Raw levels are logical (true = pressed); the backend applies any
//    active-low inversion. Edges need not alternate: a repeated level (a
//    lost edge) just extends the burst.

#include <cstdint>
#include <optional>
#include <vector>

namespace lenslet::hal {

enum class ButtonAction { Press, Release, LongPress };

struct DebounceConfig {
  int64_t settle_ns = 20'000'000;         // 20 ms: raw level stable this long ends a burst
  int64_t long_press_ns = 1'000'000'000;  // 1 s held: LongPress
};

struct DebounceEvent {
  ButtonAction action = ButtonAction::Press;
  int64_t timestamp_ns = 0;
};

class Debouncer {
 public:
  // Throws std::invalid_argument unless 0 < settle_ns < long_press_ns.
  explicit Debouncer(DebounceConfig config = {}, bool pressed = false);

  // A raw edge: the level right after it, and when it happened. Times must
  // not go backwards; an earlier time is treated as the latest time seen.
  // Runs on: the owner's thread (not thread-safe).
  void edge(int64_t t_ns, bool pressed);

  // Decides everything that is certain at now_ns (bursts settled, long-press
  // thresholds passed). Times before the latest time seen are ignored.
  // Runs on: the owner's thread.
  void advance(int64_t now_ns);

  // The events decided so far, oldest first; clears them.
  // Runs on: the owner's thread.
  std::vector<DebounceEvent> takeEvents();

  // When advance() could next decide something; nullopt if nothing is
  // pending (idle, or held after LongPress). Arm a timer for it.
  std::optional<int64_t> nextDeadline() const;

  bool pressed() const { return stable_; }  // the debounced state
  const DebounceConfig& config() const { return config_; }

 private:
  std::optional<int64_t> longPressDue() const;
  void emit(ButtonAction action, int64_t t_ns) { events_.push_back({action, t_ns}); }

  DebounceConfig config_;
  bool stable_ = false;                   // debounced state
  bool raw_ = false;                      // level after the latest edge
  int64_t now_ = INT64_MIN;               // latest time seen
  int64_t last_edge_ = 0;                 // time of the latest edge
  std::optional<int64_t> burst_start_;    // first edge of the burst being settled
  std::optional<int64_t> pressed_since_;  // timestamp of the current press
  bool long_press_done_ = false;          // LongPress emitted (or ruled out) for this press
  std::vector<DebounceEvent> events_;
};

}  // namespace lenslet::hal
