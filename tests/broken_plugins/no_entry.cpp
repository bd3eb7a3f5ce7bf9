// A shared object named like a plugin but without BCPO_PLUGIN.
extern "C" __attribute__((visibility("default"))) int not_a_plugin() {
  return 42;
}
