#include "hal/kinect2/command_protocol.h"

#include <cstdio>
#include <utility>

#include "pipeline/kinect2/byte_io.h"

namespace lenslet::hal::kinect2 {

using namespace lenslet::kinect2::byte_io;
namespace {

Command make(uint32_t id, std::vector<uint32_t> params, uint32_t max_bytes, uint32_t min_bytes,
             std::string name) {
  return Command{id, std::move(params), max_bytes, min_bytes, std::move(name)};
}

std::string hex(uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%02x", value);
  return text;
}

}  // namespace

Command readFirmwareVersionsCommand() {
  return make(command_id::kReadFirmwareVersions, {}, 0x200, 0x200, "READ_FIRMWARE_VERSIONS");
}

Command readHardwareInfoCommand() {
  return make(command_id::kReadHardwareInfo, {}, 0x5C, 0x5C, "READ_HARDWARE_INFO");
}

Command readDataPageCommand(uint32_t page) {
  switch (page) {
    case data_page::kSerial:
      return make(command_id::kReadDataPage, {page}, 0x80, 0x80, "READ_DATA_PAGE 1 (serial)");
    case data_page::kP0Tables:
      return make(command_id::kReadDataPage, {page}, 0x1C0000, 1'302'572,
                  "READ_DATA_PAGE 2 (P0 tables)");
    case data_page::kDepthParams:
      return make(command_id::kReadDataPage, {page}, 0x1C0000, 92,
                  "READ_DATA_PAGE 3 (depth parameters)");
    case data_page::kColorParams:
      return make(command_id::kReadDataPage, {page}, 0x1C0000, 12'981,
                  "READ_DATA_PAGE 4 (colour parameters)");
    default:
      return make(command_id::kReadDataPage, {page}, 0x1C0000, 0,
                  "READ_DATA_PAGE " + std::to_string(page));
  }
}

Command readStatusCommand() {
  return make(command_id::kReadStatus, {kStatusParam}, 4, 4, "READ_STATUS");
}

Command initStreamsCommand() {
  return make(command_id::kInitStreams, {}, 0, 0, "INIT_STREAMS");
}

Command setStreamingCommand(bool on) {
  return make(command_id::kSetStreaming, {on ? 1u : 0u}, 0, 0,
              on ? "SET_STREAMING on" : "SET_STREAMING off");
}

Command setModeCommand(uint32_t p0, uint32_t p1, uint32_t p2, uint32_t p3) {
  return make(command_id::kSetMode, {p0, p1, p2, p3}, 0, 0, "SET_MODE");
}

Command stopCommand() {
  return make(command_id::kStop, {}, 0, 0, "STOP");
}

std::vector<uint8_t> encodeRequest(uint32_t sequence, const Command& command) {
  std::vector<uint8_t> bytes;
  bytes.reserve(kRequestHeaderBytes + 4 * command.params.size());
  appendU32(bytes, kRequestMagic);
  appendU32(bytes, sequence);
  appendU32(bytes, command.max_response_bytes);
  appendU32(bytes, command.id);
  appendU32(bytes, 0);
  for (const uint32_t p : command.params) {
    appendU32(bytes, p);
  }
  return bytes;
}

Result<Request> parseRequest(std::span<const uint8_t> bytes) {
  if (bytes.size() != 20 && bytes.size() != 24 && bytes.size() != 36) {
    return Error::device("command request of " + std::to_string(bytes.size()) +
                         " bytes, expected 20, 24 or 36");
  }
  Request r;
  r.magic = readU32(bytes, 0);
  r.sequence = readU32(bytes, 4);
  r.max_response_bytes = readU32(bytes, 8);
  r.id = readU32(bytes, 12);
  r.reserved = readU32(bytes, 16);
  for (size_t offset = kRequestHeaderBytes; offset < bytes.size(); offset += 4) {
    r.params.push_back(readU32(bytes, offset));
  }
  return r;
}

std::vector<uint8_t> encodeCompletion(uint32_t sequence, uint32_t status) {
  std::vector<uint8_t> bytes;
  appendU32(bytes, kCompletionMagic);
  appendU32(bytes, sequence);
  appendU32(bytes, status);
  appendU32(bytes, 0);
  return bytes;
}

bool isCompletion(std::span<const uint8_t> bytes) {
  return bytes.size() == kCompletionBytes && readU32(bytes, 0) == kCompletionMagic;
}

CommandChannel::CommandChannel(UsbDevice& device, int attempts, unsigned timeout_ms)
    : device_(device), attempts_(attempts < 1 ? 1 : attempts), timeout_ms_(timeout_ms) {}

std::string CommandChannel::where(const Command& command) const {
  return device_.name() + ": command " + hex(command.id) + " " + command.name + " (sequence " +
         std::to_string(sequence_) + ")";
}

CommandChannel::Attempt CommandChannel::attempt(const Command& command,
                                                std::span<const uint8_t> request) {
  Result<size_t> written = device_.bulkWrite(kCommandOutEndpoint, request, timeout_ms_);
  if (!written) {
    return {written.error(), isTimeout(written.error())};
  }
  if (*written != request.size()) {
    return {Error::device(where(command) + ": request went out short (" + std::to_string(*written) +
                          " of " + std::to_string(request.size()) + " bytes)"),
            false};
  }
  std::vector<uint8_t> data;
  if (command.max_response_bytes > 0) {
    data.resize(command.max_response_bytes);
    Result<size_t> got = device_.bulkRead(kCommandInEndpoint, data, timeout_ms_);
    if (!got) {
      return {got.error(), isTimeout(got.error())};
    }
    data.resize(*got);
    if (isCompletion(data)) {
      return {Error::device(where(command) + ": premature response complete (no data phase)"),
              false};
    }
    if (data.size() < command.min_response_bytes) {
      return {
          Error::device(where(command) + ": response too short: " + std::to_string(data.size()) +
                        " bytes, expected at least " + std::to_string(command.min_response_bytes)),
          false};
    }
  }
  std::vector<uint8_t> completion(kCompletionBytes);
  Result<size_t> got = device_.bulkRead(kCommandInEndpoint, completion, timeout_ms_);
  if (!got) {
    return {got.error(), isTimeout(got.error())};
  }
  completion.resize(*got);
  if (!isCompletion(completion)) {
    return {Error::device(where(command) + ": no completion record after the response (" +
                          std::to_string(completion.size()) + " bytes)"),
            false};
  }
  const uint32_t echoed = readU32(completion, 4);
  if (echoed != sequence_) {
    return {
        Error::device(where(command) + ": completion echoes sequence " + std::to_string(echoed)),
        false};
  }
  return {std::move(data), false};
}

Result<std::vector<uint8_t>> CommandChannel::execute(const Command& command) {
  const std::vector<uint8_t> request = encodeRequest(sequence_, command);
  for (int n = 1;; ++n) {
    Attempt a = attempt(command, request);
    if (a.result || !a.timed_out || n >= attempts_) {
      if (!a.result) {
        const std::string tries =
            a.timed_out ? ": no answer after " + std::to_string(n) + " attempts" : "";
        const Error error{a.result.error().kind,
                          where(command) + tries + " (" + a.result.error().message + ")"};
        ++sequence_;
        return error;
      }
      if (n > 1) {
        ++retries_;
      }
      ++sequence_;
      return a.result;
    }
  }
}

}  // namespace lenslet::hal::kinect2
