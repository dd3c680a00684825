#include "hal/kinect2/depth_stream_parser.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "pipeline/kinect2/byte_io.h"

namespace lenslet::hal::kinect2 {

using namespace lenslet::kinect2::byte_io;

std::vector<uint8_t> encodeDepthFooter(const DepthSubImageFooter& footer) {
  std::vector<uint8_t> bytes(kSubImageFooterBytes, 0);
  writeU32(bytes, 0, footer.magic0);
  writeU32(bytes, 4, footer.magic1);
  writeU32(bytes, 8, footer.timestamp);
  writeU32(bytes, 12, footer.sequence);
  writeU32(bytes, 16, footer.subsequence);
  writeU32(bytes, 20, footer.length);
  writeU32(bytes, 56, 0x4BBA0014);  // the constant the cross-check sees at +56
  return bytes;
}

DepthSubImageFooter parseDepthFooter(std::span<const uint8_t> bytes) {
  DepthSubImageFooter f;
  f.magic0 = readU32(bytes, 0);
  f.magic1 = readU32(bytes, 4);
  f.timestamp = readU32(bytes, 8);
  f.sequence = readU32(bytes, 12);
  f.subsequence = readU32(bytes, 16);
  f.length = readU32(bytes, 20);
  return f;
}

DepthStreamParser::DepthStreamParser(FrameHandler handler)
    : handler_(std::move(handler)), frame_(kRawFrameBytes) {
  work_.reserve(kSubImageDataBytes + kSubImageFooterBytes);
}

void DepthStreamParser::addTransfer(const CompletedTransfer& transfer) {
  for (size_t i = 0; i < transfer.packets.size(); ++i) {
    const size_t offset = i * transfer.packet_stride;
    const IsoPacketResult& p = transfer.packets[i];
    if (offset >= transfer.data.size()) {
      break;
    }
    const size_t length =
        std::min<size_t>({p.actual_length, transfer.packet_stride, transfer.data.size() - offset});
    addPacket(transfer.data.subspan(offset, length), p.status);
  }
}

void DepthStreamParser::addPacket(std::span<const uint8_t> data, TransferStatus status) {
  if (status != TransferStatus::Completed) {
    ++stats_.lost_packets;
    work_.clear();
    skipping_ = true;
    return;
  }
  if (data.empty()) {
    work_.clear();
    skipping_ = false;
    return;
  }
  if (skipping_) {
    // The short last packet of a sub-image ends the damaged one.
    if (data.size() == kDepthLastPacketBytes) {
      skipping_ = false;
    }
    return;
  }
  const size_t whole = kSubImageDataBytes + kSubImageFooterBytes;
  if (work_.size() + data.size() == whole) {
    const std::span<const uint8_t> payload = data.first(data.size() - kSubImageFooterBytes);
    work_.insert(work_.end(), payload.begin(), payload.end());
    finishSubImage(data.last(kSubImageFooterBytes));
    work_.clear();
    return;
  }
  if (work_.size() + data.size() > kSubImageDataBytes) {
    ++stats_.oversize;
    work_.clear();
    return;
  }
  work_.insert(work_.end(), data.begin(), data.end());
}

void DepthStreamParser::finishSubImage(std::span<const uint8_t> footer_bytes) {
  const DepthSubImageFooter footer = parseDepthFooter(footer_bytes);
  if (footer.magic0 != 0 || footer.magic1 != 9 || footer.length != kSubImageDataBytes ||
      footer.subsequence >= kSubImagesInFrame || work_.size() != kSubImageDataBytes) {
    ++stats_.bad_subimages;
    return;
  }
  if (!have_sequence_ || footer.sequence != sequence_) {
    if (mask_ != 0) {
      ++stats_.incomplete_frames;  // the previous frame never reached subsequence 9
    }
    have_sequence_ = true;
    sequence_ = footer.sequence;
    mask_ = 0;
  }
  mask_ |= 1u << footer.subsequence;
  std::memcpy(frame_.data() + footer.subsequence * kSubImageDataBytes, work_.data(),
              kSubImageDataBytes);
  if (footer.subsequence + 1 == kSubImagesInFrame) {
    if (mask_ == kAllSubImages) {
      ++stats_.frames;
      handler_(RawDepthFrame{frame_, footer.sequence, footer.timestamp});
    } else {
      ++stats_.incomplete_frames;
    }
    mask_ = 0;
  }
}

}  // namespace lenslet::hal::kinect2
