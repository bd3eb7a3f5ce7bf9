// The seed of fuzz_plugin: a small shared object with the entry symbol, so that the fuzzer
// starts from an ELF library that passes every check (scripts/fuzz.sh copies it into the
// target's corpus).
extern "C" __attribute__((visibility("default"))) const void* bcpo_plugin_abi() {
  return nullptr;
}
