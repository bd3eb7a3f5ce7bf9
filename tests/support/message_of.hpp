#pragma once
// The message of the exception of type E that f() throws; the test fails when it throws none.
// For checks that look at several parts of one message (CHECK_THROWS_WITH takes one matcher).
#include <catch2/catch.hpp>

#include <string>

namespace bcpo::test {

template <class E, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  FAIL("the expected exception was not thrown");
  return {};
}

}  // namespace bcpo::test
