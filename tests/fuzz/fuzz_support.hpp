#pragma once
// What every fuzz target shares: bad input must end in a bcpo::Error (the program's clear
// message and exit code 1); any other exception, a crash, a leak or a sanitizer report is a
// finding. libFuzzer stops on an exception that escapes the target, so only bcpo::Error is
// caught here.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "bcpo/error.hpp"

namespace bcpo::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

template <typename F>
void expect_clean(F&& body) {
  try {
    body();
  } catch (const bcpo::Error&) {
    // The refusal a user would see: fine.
  }
}

}  // namespace bcpo::fuzz
