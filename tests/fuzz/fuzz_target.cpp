// One libFuzzer target; RELOCK_FUZZ_FEED names the feed function of
// fuzz_inputs.h it drives (tests/fuzz/CMakeLists.txt builds one per target).
#include <cstddef>
#include <cstdint>

#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  relock::fuzz::RELOCK_FUZZ_FEED(data, size);
  return 0;
}
