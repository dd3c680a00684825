#include "sim/hal/sim_buttons.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "hal/settings_reader.h"
#include "pipeline/core/text_file.h"

namespace lenslet::sim {
namespace {

constexpr int64_t kMaxScriptMs = 86'400'000;  // one day

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) != 0) {
      ++i;
    }
    const size_t start = i;
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) == 0) {
      ++i;
    }
    if (i > start) {
      out.push_back(line.substr(start, i - start));
    }
  }
  return out;
}

// 'text' with quotes. Built by appending: GCC 12 warns falsely (-Wrestrict)
// on "literal" + std::string temporaries.
std::string inQuotes(std::string_view text) {
  std::string out("'");
  out.append(text).append("'");
  return out;
}

std::vector<std::string> namesOf(const SimButtonsOptions& options) {
  if (!options.buttons.empty()) {
    return options.buttons;
  }
  std::vector<std::string> names;
  for (const ButtonScriptEvent& e : options.script) {
    if (std::find(names.begin(), names.end(), e.button) == names.end()) {
      names.push_back(e.button);
    }
  }
  return names;
}

}  // namespace

Result<std::vector<ButtonScriptEvent>> parseButtonScript(std::string_view text,
                                                         const std::string& source,
                                                         int first_line) {
  std::vector<ButtonScriptEvent> events;
  std::map<std::string, int, std::less<>> pressed_at_line;  // button -> line of its press
  int64_t previous_ms = 0;
  int previous_line = 0;
  int line_no = first_line - 1;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::vector<std::string_view> t = tokens(line);
    if (t.empty()) {
      if (end == text.size()) {
        break;
      }
      continue;
    }
    const auto fail = [&](const std::string& message) {
      return Error::configuration(source + ":" + std::to_string(line_no) + ": " + message);
    };
    if (t.size() != 3) {
      return fail("expected '<milliseconds> press|release <button>', found " + inQuotes(line));
    }
    int64_t ms = -1;
    const auto [ptr, ec] = std::from_chars(t[0].data(), t[0].data() + t[0].size(), ms);
    if (ec != std::errc() || ptr != t[0].data() + t[0].size() || ms < 0 || ms > kMaxScriptMs) {
      return fail(inQuotes(t[0]) + " is not a time in milliseconds (0 .. " +
                  std::to_string(kMaxScriptMs) + ")");
    }
    if (t[1] != "press" && t[1] != "release") {
      return fail("the action must be press or release, not " + inQuotes(t[1]));
    }
    if (!events.empty() && ms < previous_ms) {
      return fail("time " + std::to_string(ms) + " ms is before " + std::to_string(previous_ms) +
                  " ms (line " + std::to_string(previous_line) + ")");
    }
    const bool press = t[1] == "press";
    const std::string button(t[2]);
    const auto held = pressed_at_line.find(button);
    if (press && held != pressed_at_line.end()) {
      return fail(inQuotes(button) + " is already pressed (line " + std::to_string(held->second) +
                  ")");
    }
    if (!press && held == pressed_at_line.end()) {
      return fail(inQuotes(button) + " is released but not pressed");
    }
    if (press) {
      pressed_at_line.emplace(button, line_no);
    } else {
      pressed_at_line.erase(held);
    }
    events.push_back(ButtonScriptEvent{ms * hal::kNsPerMs, press, button, line_no});
    previous_ms = ms;
    previous_line = line_no;
    if (end == text.size()) {
      break;
    }
  }
  return events;
}

Result<std::vector<ButtonScriptEvent>> loadButtonScript(const std::filesystem::path& path) {
  Result<std::string> text = readTextFile(path, "button script");
  if (!text) {
    return text.error();
  }
  return parseButtonScript(*text, path.string());
}

SimButtons::SimButtons(hal::Clock& clock, SimButtonsOptions options)
    : ButtonInput(clock, namesOf(options), options.debounce) {
  const std::vector<std::string>& names = buttonNames();
  const BounceSpec& bounce = options.bounce;
  if (bounce.enabled && (bounce.window_ns <= 0 || bounce.window_ns >= options.debounce.settle_ns ||
                         bounce.max_pairs < 1)) {
    throw std::invalid_argument(
        "SimButtons: the bounce window must be positive and below the settle time, with at "
        "least one pair");
  }
  // Check the order the parser checks too: options may be built by hand.
  std::map<std::string, bool> held;
  int64_t previous = 0;
  for (const ButtonScriptEvent& e : options.script) {
    if (std::find(names.begin(), names.end(), e.button) == names.end()) {
      throw std::invalid_argument("SimButtons: script line " + std::to_string(e.line) +
                                  " names an unknown button '" + e.button + "'");
    }
    if (e.at_ns < previous || held[e.button] == e.press) {
      throw std::invalid_argument("SimButtons: script line " + std::to_string(e.line) +
                                  " is out of order");
    }
    held[e.button] = e.press;
    previous = e.at_ns;
  }

  std::mt19937 rng(bounce.seed);
  for (size_t i = 0; i < options.script.size(); ++i) {
    const ButtonScriptEvent& e = options.script[i];
    const size_t button =
        static_cast<size_t>(std::find(names.begin(), names.end(), e.button) - names.begin());
    timeline_.push_back(hal::RawEdge{button, e.press, e.at_ns});
    if (!bounce.enabled) {
      continue;
    }
    int64_t window = bounce.window_ns;
    for (size_t j = i + 1; j < options.script.size(); ++j) {
      if (options.script[j].button == e.button) {
        window = std::min(window, (options.script[j].at_ns - e.at_ns) / 2);
        break;
      }
    }
    const int pairs = 1 + static_cast<int>(rng() % static_cast<uint32_t>(bounce.max_pairs));
    if (window < 2 * pairs + 1) {
      continue;  // no room to bounce
    }
    std::vector<int64_t> offsets;
    for (int k = 0; k < 2 * pairs; ++k) {
      offsets.push_back(1 + static_cast<int64_t>(rng() % static_cast<uint64_t>(window - 1)));
    }
    std::sort(offsets.begin(), offsets.end());
    for (size_t k = 1; k < offsets.size(); ++k) {
      offsets[k] = std::max(offsets[k], offsets[k - 1] + 1);  // strictly increasing
    }
    for (size_t k = 0; k < offsets.size(); ++k) {
      const bool level = (k % 2 == 0) ? !e.press : e.press;
      timeline_.push_back(hal::RawEdge{button, level, e.at_ns + offsets[k]});
    }
  }
  std::stable_sort(
      timeline_.begin(), timeline_.end(),
      [](const hal::RawEdge& a, const hal::RawEdge& b) { return a.timestamp_ns < b.timestamp_ns; });

  Result<hal::UniqueFd> fd = hal::makeEventFd();
  if (!fd) {
    throw std::runtime_error("sim buttons: " + fd.error().message);
  }
  edge_fd_ = std::move(fd).value();
}

SimButtons::~SimButtons() {
  stop();
}

Result<std::unique_ptr<hal::ButtonInput>> SimButtons::create(const hal::BackendContext& ctx) {
  hal::SettingsReader reader(ctx);
  SimButtonsOptions options;
  std::string script;
  std::string script_file;
  int64_t settle_ms = options.debounce.settle_ns / hal::kNsPerMs;
  int64_t long_press_ms = options.debounce.long_press_ns / hal::kNsPerMs;
  int64_t bounce_ms = options.bounce.window_ns / hal::kNsPerMs;
  int64_t seed = options.bounce.seed;
  reader.strings("buttons", options.buttons);
  reader.text("script", script);
  reader.text("script_file", script_file);
  reader.integer("settle_ms", int64_t{1}, int64_t{1000}, settle_ms);
  reader.integer("long_press_ms", int64_t{2}, int64_t{60'000}, long_press_ms);
  reader.boolean("bounce", options.bounce.enabled);
  reader.integer("bounce_ms", int64_t{1}, int64_t{999}, bounce_ms);
  reader.integer("bounce_max", 1, 20, options.bounce.max_pairs);
  reader.integer("seed", int64_t{0}, int64_t{0xffffffff}, seed);
  if (!reader.failed()) {
    if (long_press_ms <= settle_ms) {
      reader.fail("long_press_ms", "must be above settle_ms (" + std::to_string(settle_ms) + ")");
    } else if (options.bounce.enabled && bounce_ms >= settle_ms) {
      reader.fail("bounce_ms", "must be below settle_ms (" + std::to_string(settle_ms) +
                                   "), or the debouncer cannot hide it");
    } else if (reader.has("script") && reader.has("script_file")) {
      reader.fail("script_file", "give script or script_file, not both");
    }
    for (size_t i = 0; i < options.buttons.size() && !reader.failed(); ++i) {
      const std::string& b = options.buttons[i];
      const bool blank = b.empty() || std::any_of(b.begin(), b.end(), [](char c) {
                           return std::isspace(static_cast<unsigned char>(c)) != 0;
                         });
      if (blank || std::count(options.buttons.begin(), options.buttons.end(), b) > 1) {
        reader.fail("buttons", "names must be unique, non-empty and without spaces ('" + b + "')");
      }
    }
  }
  if (Status status = reader.finish(); !status) {
    return status.error();
  }
  options.debounce = {settle_ms * hal::kNsPerMs, long_press_ms * hal::kNsPerMs};
  options.bounce.window_ns = bounce_ms * hal::kNsPerMs;
  options.bounce.seed = static_cast<uint32_t>(seed);

  std::string script_source;
  if (!script_file.empty()) {
    const std::filesystem::path path = std::filesystem::path(script_file).is_absolute()
                                           ? std::filesystem::path(script_file)
                                           : ctx.base_dir / script_file;
    Result<std::vector<ButtonScriptEvent>> events = loadButtonScript(path);
    if (!events) {
      return events.error();
    }
    options.script = std::move(events).value();
    script_source = path.string();
  } else if (!script.empty()) {
    // Line numbers in the settings file when they can be told: a multi-line
    // string spans (its newlines + 1) lines if TOML trimmed a leading newline.
    const toml::node* node = ctx.settings->get("script");
    const auto begin = static_cast<int>(node->source().begin.line);
    const auto span = static_cast<int>(node->source().end.line) - begin;
    const auto newlines = static_cast<int>(std::count(script.begin(), script.end(), '\n'));
    std::string source = reader.source();
    int first_line = 1;
    if (begin > 0 && (span == newlines || span == newlines + 1)) {
      first_line = begin + (span - newlines);
    } else {
      source += " (" + reader.dotted("script") + ")";
    }
    Result<std::vector<ButtonScriptEvent>> events = parseButtonScript(script, source, first_line);
    if (!events) {
      return events.error();
    }
    options.script = std::move(events).value();
    script_source = source;
  }
  if (!options.buttons.empty()) {
    for (const ButtonScriptEvent& e : options.script) {
      if (std::find(options.buttons.begin(), options.buttons.end(), e.button) ==
          options.buttons.end()) {
        std::string known;
        for (const std::string& b : options.buttons) {
          known += (known.empty() ? "" : ", ") + b;
        }
        return Error::configuration(script_source + ":" + std::to_string(e.line) +
                                    ": unknown button '" + e.button + "'; " +
                                    reader.dotted("buttons") + " lists " + known);
      }
    }
  }
  return std::unique_ptr<hal::ButtonInput>(
      std::make_unique<SimButtons>(ctx.clock, std::move(options)));
}

Status SimButtons::startDevice() {
  {
    const std::lock_guard lock(mutex_);
    pending_.clear();
    hal::drainEventFd(edge_fd_.get());
  }
  if (Status status = watchFd(edge_fd_.get()); !status) {
    return status;
  }
  const int64_t t0 = clock().nowNs();
  std::unique_ptr<hal::Clock::Waiter> waiter = clock().createWaiter();  // busy before it runs
  thread_ = std::jthread([this, t0, w = std::move(waiter)](std::stop_token stop) mutable {
    run(stop, std::move(w), t0);
  });
  return Ok{};
}

void SimButtons::stopDevice() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
  [[maybe_unused]] const Status status = unwatchFd(edge_fd_.get());
  const std::lock_guard lock(mutex_);
  pending_.clear();
  hal::drainEventFd(edge_fd_.get());
}

void SimButtons::readRawEdges(std::vector<hal::RawEdge>& out) {
  const std::lock_guard lock(mutex_);
  out.insert(out.end(), pending_.begin(), pending_.end());
  pending_.clear();
  hal::drainEventFd(edge_fd_.get());
}

void SimButtons::run(const std::stop_token& stop, std::unique_ptr<hal::Clock::Waiter> waiter,
                     int64_t t0) {
  size_t next = 0;
  while (next < timeline_.size()) {
    const int64_t at = t0 + timeline_[next].timestamp_ns;
    if (!waiter->sleepUntil(at, stop)) {
      return;
    }
    const std::lock_guard lock(mutex_);
    while (next < timeline_.size() && t0 + timeline_[next].timestamp_ns <= at) {
      hal::RawEdge edge = timeline_[next++];
      edge.timestamp_ns += t0;
      pending_.push_back(edge);
    }
    hal::signalEventFd(edge_fd_.get());
  }
}

}  // namespace lenslet::sim
