#include "sim/hal/frame_generator.h"

#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace lenslet::sim {
namespace {

struct GeneratorRegistry {
  std::mutex mutex;
  std::map<std::string, FrameGeneratorFactory, std::less<>> factories;
};

GeneratorRegistry& registry() {
  static GeneratorRegistry instance;
  return instance;
}

}  // namespace

FrameGenerator::~FrameGenerator() = default;

void registerFrameGenerator(const std::string& name, FrameGeneratorFactory factory) {
  if (name.empty() || !factory) {
    throw std::logic_error("registerFrameGenerator: empty name or factory");
  }
  GeneratorRegistry& r = registry();
  const std::lock_guard lock(r.mutex);
  if (!r.factories.emplace(name, std::move(factory)).second) {
    throw std::logic_error("frame generator '" + name + "' registered twice");
  }
}

Result<std::unique_ptr<FrameGenerator>> createFrameGenerator(std::string_view name,
                                                             const hal::BackendContext& ctx) {
  FrameGeneratorFactory factory;
  {
    GeneratorRegistry& r = registry();
    const std::lock_guard lock(r.mutex);
    const auto it = r.factories.find(name);
    if (it == r.factories.end()) {
      std::string known;
      for (const auto& entry : r.factories) {
        known += (known.empty() ? "" : ", ") + entry.first;
      }
      return Error::configuration("unknown frame generator '" + std::string(name) +
                                  "'; registered: " + (known.empty() ? "none" : known));
    }
    factory = it->second;
  }
  return factory(ctx);
}

std::vector<std::string> frameGenerators() {
  GeneratorRegistry& r = registry();
  const std::lock_guard lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& entry : r.factories) {
    names.push_back(entry.first);
  }
  return names;
}

}  // namespace lenslet::sim
