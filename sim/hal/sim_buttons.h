#pragma once
// The simulated buttons: a real ButtonInput backend whose "GPIO lines" play
// a script of timed presses and releases on the (simulated) clock, with
// contact bounce. Raw edges reach the base class the way GPIO line events
// do (a queue behind an fd, drained on the event loop), and the shared
// Debouncer turns them into events, so bounce never counts twice.
//
// Script: one event a line, "<milliseconds> press|release <button>", times
// from start(), not decreasing; '#' starts a comment; blank lines are
// skipped. A button must be released before it is pressed again and pressed
// before it is released. A press with no release is a stuck button.
// Button names are free strings (no spaces).
//
// Bounce (seeded, so runs repeat exactly): each scripted transition at t
// becomes the edge at t followed by 1 .. bounce_max extra pairs of opposite
// and original edges within bounce_ms after t (never past half the time to
// that button's next transition). The first edge is at the scripted time,
// so a debounced event's timestamp equals the scripted time; it is reported
// settle_ms after the bouncing stops.
//
// Settings ([buttons.sim]):
//   buttons = ["preset1", "preset2", "preset3", "next", "mode"]  # default: those in the script
//   script = """
//   1000 press next
//   1150 release next
//   """                           # or script_file = "buttons.txt" (relative to the settings file)
//   settle_ms = 20                # debounce settle time, 1 .. 1000
//   long_press_ms = 1000          # settle_ms < long_press_ms <= 60000
//   bounce = true
//   bounce_ms = 3                 # 1 .. settle_ms - 1
//   bounce_max = 3                # extra edge pairs per transition, 1 .. 20
//   seed = 1234

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "hal/backend_registry.h"
#include "hal/buttons.h"
#include "hal/unique_fd.h"
#include "pipeline/core/result.h"

namespace lenslet::sim {

struct ButtonScriptEvent {
  int64_t at_ns = 0;  // from start()
  bool press = true;
  std::string button;
  int line = 0;  // in the script, for messages
};

// Errors read "<source>:<line>: <what is wrong>", line counted from first_line.
Result<std::vector<ButtonScriptEvent>> parseButtonScript(std::string_view text,
                                                         const std::string& source,
                                                         int first_line = 1);
Result<std::vector<ButtonScriptEvent>> loadButtonScript(const std::filesystem::path& path);

struct BounceSpec {
  bool enabled = true;
  int64_t window_ns = 3'000'000;  // 3 ms
  int max_pairs = 3;
  uint32_t seed = 1234;
};

struct SimButtonsOptions {
  std::vector<std::string>
      buttons;  // empty: the buttons named in the script, in order of appearance
  std::vector<ButtonScriptEvent> script;
  hal::DebounceConfig debounce;
  BounceSpec bounce;
};

class SimButtons final : public hal::ButtonInput {
 public:
  // Throws std::invalid_argument if the script names a button not in
  // `buttons`, breaks the press/release order, or the bounce window is not
  // below the settle time; std::runtime_error if fds cannot be created.
  SimButtons(hal::Clock& clock, SimButtonsOptions options);
  ~SimButtons() override;

  // The "sim" buttons backend's factory (settings above).
  // Runs on: any thread (start-up).
  static Result<std::unique_ptr<hal::ButtonInput>> create(const hal::BackendContext& ctx);

  // The raw edges the script expands to, times from start() (for tests).
  // Runs on: any thread (fixed at construction).
  const std::vector<hal::RawEdge>& rawTimeline() const { return timeline_; }

 protected:
  Status startDevice() override;
  void stopDevice() override;
  void readRawEdges(std::vector<hal::RawEdge>& out) override;

 private:
  void run(const std::stop_token& stop, std::unique_ptr<hal::Clock::Waiter> waiter, int64_t t0);

  std::vector<hal::RawEdge> timeline_;
  hal::UniqueFd edge_fd_;  // readable while pending_ is not empty ("the line fd")
  std::mutex mutex_;
  std::vector<hal::RawEdge> pending_;
  std::jthread thread_;
};

}  // namespace lenslet::sim
