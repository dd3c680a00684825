#pragma once
// Errors as values at boundaries that fail often (files, devices). GCC 12 has
// no std::expected, so this is a small stand-in with the same shape.

#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace lenslet {

// What a failure is decides what can be done about it: the service's exit
// code (and so whether systemd restarts it) is chosen from the kind alone,
// in one place (firmware/exit_codes.h).
enum class ErrorKind {
  Configuration,  // the configuration, or a file it names, is wrong: fix it; retrying won't help
  Device,         // a device is missing, busy or failing: it may come back
  Io,             // reading or writing a file or folder failed
  Internal,       // a broken promise inside Lenslet
};

// "configuration", "device", "I/O", "internal".
std::string_view errorKindName(ErrorKind kind);

struct Error {
  ErrorKind kind;
  std::string message;  // says what failed and where (file, line, key, device)

  static Error configuration(std::string message) {
    return {ErrorKind::Configuration, std::move(message)};
  }
  static Error device(std::string message) { return {ErrorKind::Device, std::move(message)}; }
  static Error io(std::string message) { return {ErrorKind::Io, std::move(message)}; }
  static Error internal(std::string message) { return {ErrorKind::Internal, std::move(message)}; }

  // The same failure, of the same kind, with "<context>: " before the message.
  Error within(std::string_view context) const {
    return {kind, std::string(context) + ": " + message};
  }
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const { return std::get<Error>(v_); }

 private:
  std::variant<T, Error> v_;
};

// For operations that return nothing on success.
struct Ok {};
using Status = Result<Ok>;

}  // namespace lenslet
