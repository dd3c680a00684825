#include "hal/settings_reader.h"

#include <utility>

#include "hal/backend_registry.h"

namespace lenslet::hal {

SettingsReader::SettingsReader(const BackendContext& ctx)
    : SettingsReader(ctx.settings, ctx.settings_source, ctx.settings_path) {}

SettingsReader::SettingsReader(const toml::table* table, std::string source, std::string path)
    : reader_(table, std::move(source), std::move(path)) {}

void SettingsReader::tables(std::string_view key,
                            const std::function<void(SettingsReader&)>& each) {
  for (TomlReader& element : reader_.tables(key)) {
    if (failed()) {
      return;
    }
    SettingsReader reader(std::move(element));
    each(reader);
    [[maybe_unused]] const Status status = reader.finish();
  }
}

}  // namespace lenslet::hal
