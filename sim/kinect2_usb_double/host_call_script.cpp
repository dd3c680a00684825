#include "sim/kinect2_usb_double/host_call_script.h"

#include "hal/kinect2/command_protocol.h"

namespace lenslet::sim::kinect2_usb_double {

namespace k2 = hal::kinect2;

namespace {

// A trailing '*' marks an operation that may repeat (the status poll).
struct Phase {
  const char* name;
  std::vector<std::string> ops;
  std::vector<int> next;
};

const std::vector<Phase>& phases() {
  static const std::vector<Phase> kPhases = {
      {"open",
       {"get_configuration", "claim 0", "claim 1", "control 00 31 0028 0000", "alt 1 0",
        "control 00 03 0030 0000", "control 00 03 0031 0000", "control 01 03 0000 0300",
        "iso_bpi 1 1 84"},
       {1, 4}},
      {"start",
       {"control 01 03 0000 0000", "cmd 02", "cmd 14", "cmd 22 1", "cmd 22 3", "cmd 22 2",
        "cmd 22 4", "cmd 4b 1 6553700 0 0", "cmd 4b 0 0 0 0", "cmd 16 589824*", "cmd 09", "alt 1 1",
        "cmd 16 589824", "cmd 2b 1"},
       {2}},
      {"stop",
       {"alt 1 0", "cmd 4b 1 6553700 0 0", "cmd 4b 0 0 0 0", "cmd 0a", "cmd 2b 0", "cmd 4b 1 0 0 0",
        "cmd 4b 0 0 0 0", "cmd 4b 1 0 0 0", "cmd 4b 0 0 0 0", "control 01 03 0000 0300"},
       {1, 3}},
      {"close", {"cmd 4b 1 6553700 0 0", "cmd 4b 0 0 0 0", "release 0", "release 1"}, {}},
      // A probe reads the firmware table without starting (Kinect2Device::readFirmware).
      {"probe", {"control 01 03 0000 0000", "cmd 02", "control 01 03 0000 0300"}, {1, 3}},
  };
  return kPhases;
}

std::string plain(const std::string& op) {
  return !op.empty() && op.back() == '*' ? op.substr(0, op.size() - 1) : op;
}

bool repeatable(const std::string& op) {
  return !op.empty() && op.back() == '*';
}

}  // namespace

void HostCallScript::restart() {
  phase_ = 0;
  previous_phase_ = 0;
  index_ = 0;
}

std::optional<std::string> HostCallScript::check(const std::string& op) {
  const std::vector<Phase>& all = phases();
  const Phase& current = all[static_cast<size_t>(phase_)];
  if (index_ < current.ops.size()) {
    if (op == plain(current.ops[index_])) {
      ++index_;
      return std::nullopt;
    }
    if (index_ > 0 && repeatable(current.ops[index_ - 1]) && op == plain(current.ops[index_ - 1])) {
      return std::nullopt;
    }
    // Phases that begin alike (start and probe): switch to the one that fits.
    for (const int n : all[static_cast<size_t>(previous_phase_)].next) {
      const Phase& other = all[static_cast<size_t>(n)];
      if (n == phase_ || other.ops.size() <= index_ || plain(other.ops[index_]) != op) {
        continue;
      }
      bool same_prefix = true;
      for (size_t i = 0; i < index_; ++i) {
        same_prefix = same_prefix && plain(other.ops[i]) == plain(current.ops[i]);
      }
      if (same_prefix) {
        phase_ = n;
        ++index_;
        return std::nullopt;
      }
    }
    return std::string(current.name) + " step " + std::to_string(index_ + 1) + ": expected '" +
           plain(current.ops[index_]) + "', got '" + op + "'";
  }
  for (const int n : current.next) {
    if (plain(all[static_cast<size_t>(n)].ops.front()) == op) {
      previous_phase_ = phase_;
      phase_ = n;
      index_ = 1;
      return std::nullopt;
    }
  }
  std::string expected;
  for (const int n : current.next) {
    expected +=
        (expected.empty() ? "'" : " or '") + plain(all[static_cast<size_t>(n)].ops.front()) + "'";
  }
  return "after " + std::string(current.name) + ": expected " +
         (expected.empty() ? std::string("nothing") : expected) + ", got '" + op + "'";
}

std::optional<uint32_t> expectedMaxResponse(uint32_t id, const std::vector<uint32_t>& params) {
  switch (id) {
    case k2::command_id::kReadFirmwareVersions:
      return 0x200;
    case k2::command_id::kReadHardwareInfo:
      return 0x5C;
    case k2::command_id::kReadDataPage:
      return !params.empty() && params[0] == k2::data_page::kSerial ? 0x80 : 0x1C0000;
    case k2::command_id::kReadStatus:
      return 4;
    case k2::command_id::kInitStreams:
    case k2::command_id::kSetStreaming:
    case k2::command_id::kSetMode:
    case k2::command_id::kStop:
      return 0;
    default:
      return std::nullopt;
  }
}

size_t expectedParams(uint32_t id) {
  switch (id) {
    case k2::command_id::kReadDataPage:
    case k2::command_id::kReadStatus:
    case k2::command_id::kSetStreaming:
      return 1;
    case k2::command_id::kSetMode:
      return 4;
    default:
      return 0;
  }
}

}  // namespace lenslet::sim::kinect2_usb_double
