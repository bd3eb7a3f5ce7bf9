// The registry's look at a plugin file before dlopen: the ELF header, the program headers and
// loadable segments against the file's size, and the entry symbol in the dynamic symbol table.
// Whatever the bytes, the answer is a reason or "may be loaded"; nothing may escape, crash or
// read outside the file.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "bcpo/registry.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path file =
      std::filesystem::temp_directory_path() /
      ("bcpo_fuzz_plugin_" + std::to_string(::getpid()) + ".so");
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  bcpo::fuzz::expect_clean([&] { (void)bcpo::plugin_file_problem(file); });
  return 0;
}
