// The main of every Catch2 test program. Tests write their files under
// /tmp/bcpo_<suite>_<pid>/ (tests/support/run_command.hpp); ctest runs each test case as a
// process of its own, so without this every run of the suite left hundreds of folders behind.
// They are removed when every test passed and kept for a look when one failed.
#define CATCH_CONFIG_RUNNER
#include <unistd.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace {

void remove_this_process_temp_dirs() {
  namespace fs = std::filesystem;
  const std::string suffix = "_" + std::to_string(::getpid());
  std::error_code ec;
  const fs::path tmp = fs::temp_directory_path(ec);
  if (ec)
    return;
  std::vector<fs::path> ours;
  for (fs::directory_iterator it(tmp, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("bcpo_", 0) == 0 && name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      ours.push_back(it->path());
  }
  for (const fs::path& dir : ours)
    fs::remove_all(dir, ec);
}

}  // namespace

int main(int argc, char* argv[]) {
  const int failures = Catch::Session().run(argc, argv);
  if (failures == 0)
    remove_this_process_temp_dirs();
  return failures;
}
