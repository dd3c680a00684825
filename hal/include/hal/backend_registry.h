#pragma once
// Backends by name. The service reads a backend name from its configuration
// ("sim", later "kms", "gpiod", "kinect2") and asks the registry; it never
// names a concrete backend class.
//
// Registration is explicit: each backend family has one function that
// registers all of its backends (lenslet::sim::registerSimBackends() in
// sim/hal/sim_backends.h), and the program calls the functions of the
// families it links. Self-registering static objects are not used: in a
// static library nothing references them, so the linker drops them and the
// backend silently disappears. The explicit call references the family's
// object files, which keeps them linked, and needs no whole-archive or
// object-library tricks in CMake.
//
// Each factory parses its own settings table strictly (unknown keys, wrong
// types and out-of-range values are Errors naming file:line:key; see
// settings_reader.h) and returns the backend not yet started.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "hal/buttons.h"
#include "hal/clock.h"
#include "hal/depth_camera.h"
#include "hal/display.h"
#include "pipeline/core/result.h"

namespace lenslet::hal {

struct BackendContext {
  Clock& clock;  // the backend's time; must outlive the backend
  const toml::table* settings =
      nullptr;                     // the backend's table, e.g. [camera.sim]; nullptr: defaults
  std::string settings_source;     // the file it came from, for messages
  std::string settings_path;       // the table's dotted name, e.g. "camera.sim"
  std::filesystem::path base_dir;  // relative paths in the settings resolve against it
};

template <typename T>
using BackendFactory = std::function<Result<std::unique_ptr<T>>(const BackendContext&)>;

// Throw std::logic_error if the name is empty or already registered for
// that kind (a programming error).
// Runs on: any thread (start-up).
void registerCameraBackend(const std::string& name, BackendFactory<DepthCamera> factory);
void registerDisplayBackend(const std::string& name, BackendFactory<Display> factory);
void registerButtonBackend(const std::string& name, BackendFactory<ButtonInput> factory);

// An unknown name is an Error listing the registered names.
// Runs on: any thread (start-up).
Result<std::unique_ptr<DepthCamera>> createCamera(std::string_view name, const BackendContext& ctx);
Result<std::unique_ptr<Display>> createDisplay(std::string_view name, const BackendContext& ctx);
Result<std::unique_ptr<ButtonInput>> createButtons(std::string_view name,
                                                   const BackendContext& ctx);

// What a camera backend can see without opening a stream, for `lenslet
// probe` (a user's first step). A backend that can enumerate devices
// registers a probe beside its factory; a probe never throws, and reports a
// device it cannot query as a CameraInfo with `problem` set.
struct CameraInfo {
  std::string backend;             // the registered name ("kinect2", "v4l2", ...)
  std::string kind;                // e.g. "Kinect v2", "V4L2 depth node"
  std::string id;                  // how to choose it: serial, /dev path, folder
  std::string firmware;            // empty if not known
  std::vector<std::string> modes;  // e.g. "depth 512x424@30", "colour 1920x1080@30 MJPEG"
  std::string problem;             // set: seen but not usable (permissions, busy, ...)
};

using CameraProbe = std::function<std::vector<CameraInfo>()>;

// Throws std::logic_error for an empty name or a second probe for it.
// Runs on: any thread (start-up).
void registerCameraProbe(const std::string& name, CameraProbe probe);

// Every registered probe's findings, by backend name.
// Runs on: any thread.
std::vector<CameraInfo> probeCameras();

// Registered names, sorted.
// Runs on: any thread.
std::vector<std::string> cameraBackends();
std::vector<std::string> displayBackends();
std::vector<std::string> buttonBackends();

}  // namespace lenslet::hal
