#pragma once
// Version numbers of the framework and of the plugin binary interface.
#include <cstdint>

namespace bcpo {

inline constexpr const char* kVersion = "0.1.0";

// Bumped whenever a change to an SDK header alters what a compiled plugin sees (a virtual
// function, a struct layout, a factory signature). The registry refuses a plugin built against
// another number before it calls anything else in it.
// 8: the layouts of nn::Adam, nn::Linear and WorkerPool (changed under 7 without a bump)
// 9: Env::generalized_coordinates, the renderer plugin kind (bcpo/renderer.hpp)
inline constexpr std::uint32_t kPluginApiVersion = 9;

}  // namespace bcpo
