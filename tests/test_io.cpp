// The JSON text helpers every summary file is written with.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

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
