#pragma once
// Symbols of the SDK that must stay visible when a plugin is compiled with -fvisibility=hidden:
// exception types and interfaces, whose type information must be one and the same in the core,
// the registry and every plugin (catching by type, dynamic_cast).
#define BCPO_API __attribute__((visibility("default")))
