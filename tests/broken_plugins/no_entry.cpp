// A shared object named like a plugin but without BCPO_PLUGIN. Its initializer aborts: the
// registry must turn it away from its symbol table, before dlopen would run it.
#include <cstdio>
#include <cstdlib>

__attribute__((constructor)) static void abort_when_loaded() {
  std::fputs("bcpo_no_entry.so was loaded: its initializer ran\n", stderr);
  std::abort();
}

extern "C" __attribute__((visibility("default"))) int not_a_plugin() {
  return 42;
}
