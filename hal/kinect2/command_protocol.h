#pragma once
// The Kinect v2 command protocol on bulk 0x02 OUT / 0x81 IN (docs/spec/kinect2-usb.md §2): a
// request with magic and sequence number, an optional data phase, then a
// 16-byte completion record echoing the sequence.
//
// A command whose request or response times out is sent again with the same
// sequence number, up to `attempts` times; then it is an Error naming the
// device, the command and the last failure. Any other failure (device gone,
// a malformed response) is an Error at once.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hal/kinect2/usb_transport.h"
#include "pipeline/core/result.h"

namespace lenslet::hal::kinect2 {

constexpr uint32_t kRequestMagic = 0x06022009;
constexpr uint32_t kCompletionMagic = 0x0A6FE000;
constexpr size_t kCompletionBytes = 16;
constexpr size_t kRequestHeaderBytes = 20;

namespace command_id {
constexpr uint32_t kReadFirmwareVersions = 0x02;
constexpr uint32_t kInitStreams = 0x09;
constexpr uint32_t kStop = 0x0A;
constexpr uint32_t kReadHardwareInfo = 0x14;
constexpr uint32_t kReadStatus = 0x16;
constexpr uint32_t kReadDataPage = 0x22;
constexpr uint32_t kSetStreaming = 0x2B;
constexpr uint32_t kSetMode = 0x4B;
}  // namespace command_id

// Data pages of READ_DATA_PAGE (0x22).
namespace data_page {
constexpr uint32_t kSerial = 1;
constexpr uint32_t kP0Tables = 2;
constexpr uint32_t kDepthParams = 3;
constexpr uint32_t kColorParams = 4;
}  // namespace data_page

constexpr uint32_t kStatusParam = 0x090000;

// One command as the table of docs/spec/kinect2-usb.md §2.4 defines it.
struct Command {
  uint32_t id = 0;
  std::vector<uint32_t> params;  // 0, 1 or 4 words
  uint32_t max_response_bytes = 0;
  uint32_t min_response_bytes = 0;
  std::string name;  // for messages, e.g. "READ_DATA_PAGE 3 (depth parameters)"
};

Command readFirmwareVersionsCommand();
Command readHardwareInfoCommand();
Command readDataPageCommand(uint32_t page);
Command readStatusCommand();
Command initStreamsCommand();
Command setStreamingCommand(bool on);
Command setModeCommand(uint32_t p0, uint32_t p1, uint32_t p2, uint32_t p3);
Command stopCommand();

// Bytes of a request (20, 24 or 36).
std::vector<uint8_t> encodeRequest(uint32_t sequence, const Command& command);

struct Request {
  uint32_t magic = 0;
  uint32_t sequence = 0;
  uint32_t max_response_bytes = 0;
  uint32_t id = 0;
  uint32_t reserved = 0;
  std::vector<uint32_t> params;
};

// An Error if the size is not 20, 24 or 36 (the magic is not checked here).
Result<Request> parseRequest(std::span<const uint8_t> bytes);

std::vector<uint8_t> encodeCompletion(uint32_t sequence, uint32_t status = 0);
// Exactly 16 bytes starting with the completion magic.
bool isCompletion(std::span<const uint8_t> bytes);

class CommandChannel {
 public:
  explicit CommandChannel(UsbDevice& device, int attempts = 3, unsigned timeout_ms = 1000);

  // Sends the command with the next sequence number; the data phase (empty
  // for commands without one).
  // Runs on: the thread that owns the device (one command at a time).
  Result<std::vector<uint8_t>> execute(const Command& command);

  uint32_t nextSequence() const { return sequence_; }
  // Commands that needed more than one attempt.
  int retries() const { return retries_; }

 private:
  struct Attempt {
    Result<std::vector<uint8_t>> result;
    bool timed_out;
  };
  Attempt attempt(const Command& command, std::span<const uint8_t> request);
  std::string where(const Command& command) const;

  UsbDevice& device_;
  const int attempts_;
  const unsigned timeout_ms_;
  uint32_t sequence_ = 0;
  int retries_ = 0;
};

}  // namespace lenslet::hal::kinect2
