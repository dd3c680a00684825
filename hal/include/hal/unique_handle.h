#pragma once
// One RAII template for C handles (gpiod_chip*, drmModeRes*, ...): the
// deleter is the library's own free function, named once at the alias.
//
//   using DrmResources = UniqueHandle<drmModeRes, drmModeFreeResources>;

#include <memory>

namespace lenslet::hal {

template <auto FreeFn>
struct CHandleDeleter {
  template <typename T>
  void operator()(T* handle) const {
    if (handle != nullptr) {
      FreeFn(handle);
    }
  }
};

template <typename T, auto FreeFn>
using UniqueHandle = std::unique_ptr<T, CHandleDeleter<FreeFn>>;

}  // namespace lenslet::hal
