// The JSON text helpers every summary file is written with.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>

#include "bcpo/io.hpp"

TEST_CASE("json_number: shortest round trip, fixed significant digits, null where JSON has none") {
  CHECK(bcpo::json_number(0.1) == "0.1");
  CHECK(bcpo::json_number(-129.915165) == "-129.915165");
  CHECK(std::stod(bcpo::json_number(1.0 / 3.0)) == 1.0 / 3.0);  // reads back the same double
  CHECK(bcpo::json_number(2339.060542123, 10) == "2339.060542");
  CHECK(bcpo::json_number(0.123456789, 6) == "0.123457");
  CHECK(bcpo::json_number(1.5e-7, 6) == "1.5e-07");
  CHECK(bcpo::json_number(200000, 10) == "200000");
  CHECK(bcpo::json_number(std::nan("")) == "null");
  CHECK(bcpo::json_number(std::numeric_limits<double>::infinity(), 10) == "null");
  CHECK(bcpo::json_number(-std::numeric_limits<double>::infinity()) == "null");
}

TEST_CASE("json_string escapes quotes, backslashes and control characters") {
  CHECK(bcpo::json_string("a\"b\\c\nd") == "\"a\\\"b\\\\c\\nd\"");
}

TEST_CASE("file_name_safe keeps letters, digits and . _ + - and turns the rest into '-'") {
  CHECK(bcpo::file_name_safe("0.5:2.5:0.25") == "0.5-2.5-0.25");
  CHECK(bcpo::file_name_safe("../up one/x") == "..-up-one-x");
  CHECK(bcpo::file_name_safe("kl+z_from=2") == "kl+z_from-2");
}

TEST_CASE(
    "write_file_atomically: two writers of one file never fail, leave one whole version and no "
    "temporary") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("bcpo_atomic_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto path = dir / "grid.json";
  const std::string a(4096, 'a'), b(4096, 'b');
  std::string failure_a, failure_b;
  const auto writer = [&](const std::string& bytes, std::string& failure) {
    try {
      for (int i = 0; i < 200; ++i)
        bcpo::write_file_atomically(path, bytes);
    } catch (const std::exception& e) {
      failure = e.what();
    }
  };
  std::thread first(writer, std::cref(a), std::ref(failure_a));
  std::thread second(writer, std::cref(b), std::ref(failure_b));
  first.join();
  second.join();
  CHECK(failure_a.empty());
  CHECK(failure_b.empty());
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  CHECK((text.str() == a || text.str() == b));
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir))
    ++files;
  CHECK(files == 1);  // the temporaries are gone
  std::filesystem::remove_all(dir);
}
