#include "hal/backend_registry.h"

#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace lenslet::hal {
namespace {

template <typename T>
class Registry {
 public:
  explicit Registry(const char* kind) : kind_(kind) {}

  void add(const std::string& name, BackendFactory<T> factory) {
    if (name.empty() || !factory) {
      throw std::logic_error(std::string("register ") + kind_ + " backend: empty name or factory");
    }
    const std::lock_guard lock(mutex_);
    if (!factories_.emplace(name, std::move(factory)).second) {
      throw std::logic_error(std::string(kind_) + " backend '" + name + "' registered twice");
    }
  }

  Result<std::unique_ptr<T>> create(std::string_view name, const BackendContext& ctx) const {
    BackendFactory<T> factory;
    {
      const std::lock_guard lock(mutex_);
      const auto it = factories_.find(name);
      if (it == factories_.end()) {
        return Error::configuration(unknown(name));
      }
      factory = it->second;
    }
    return factory(ctx);
  }

  std::vector<std::string> names() const {
    const std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (const auto& entry : factories_) {
      out.push_back(entry.first);
    }
    return out;
  }

 private:
  std::string unknown(std::string_view name) const {  // under mutex_
    std::string known;
    for (const auto& entry : factories_) {
      known += (known.empty() ? "" : ", ") + entry.first;
    }
    if (known.empty()) {
      known = "none (no backend family was registered, e.g. lenslet::sim::registerSimBackends())";
    }
    return "unknown " + std::string(kind_) + " backend '" + std::string(name) +
           "'; registered: " + known;
  }

  const char* kind_;
  mutable std::mutex mutex_;
  std::map<std::string, BackendFactory<T>, std::less<>> factories_;
};

Registry<DepthCamera>& cameras() {
  static Registry<DepthCamera> registry("camera");
  return registry;
}

Registry<Display>& displays() {
  static Registry<Display> registry("display");
  return registry;
}

Registry<ButtonInput>& buttons() {
  static Registry<ButtonInput> registry("buttons");
  return registry;
}

struct ProbeRegistry {
  std::mutex mutex;
  std::map<std::string, CameraProbe, std::less<>> probes;
};

ProbeRegistry& probes() {
  static ProbeRegistry registry;
  return registry;
}

}  // namespace

void registerCameraProbe(const std::string& name, CameraProbe probe) {
  if (name.empty() || !probe) {
    throw std::logic_error("register camera probe: empty name or probe");
  }
  auto& registry = probes();
  const std::lock_guard lock(registry.mutex);
  if (!registry.probes.emplace(name, std::move(probe)).second) {
    throw std::logic_error("camera probe '" + name + "' registered twice");
  }
}

std::vector<CameraInfo> probeCameras() {
  std::vector<CameraProbe> all;
  {
    auto& registry = probes();
    const std::lock_guard lock(registry.mutex);
    for (const auto& entry : registry.probes) {
      all.push_back(entry.second);
    }
  }
  std::vector<CameraInfo> found;
  for (const auto& probe : all) {  // outside the lock: a probe may take a while
    auto infos = probe();
    found.insert(found.end(), infos.begin(), infos.end());
  }
  return found;
}

void registerCameraBackend(const std::string& name, BackendFactory<DepthCamera> factory) {
  cameras().add(name, std::move(factory));
}

void registerDisplayBackend(const std::string& name, BackendFactory<Display> factory) {
  displays().add(name, std::move(factory));
}

void registerButtonBackend(const std::string& name, BackendFactory<ButtonInput> factory) {
  buttons().add(name, std::move(factory));
}

Result<std::unique_ptr<DepthCamera>> createCamera(std::string_view name,
                                                  const BackendContext& ctx) {
  return cameras().create(name, ctx);
}

Result<std::unique_ptr<Display>> createDisplay(std::string_view name, const BackendContext& ctx) {
  return displays().create(name, ctx);
}

Result<std::unique_ptr<ButtonInput>> createButtons(std::string_view name,
                                                   const BackendContext& ctx) {
  return buttons().create(name, ctx);
}

std::vector<std::string> cameraBackends() {
  return cameras().names();
}
std::vector<std::string> displayBackends() {
  return displays().names();
}
std::vector<std::string> buttonBackends() {
  return buttons().names();
}

}  // namespace lenslet::hal
