// The fuzz targets' inputs in the normal suite (gcc, no libFuzzer): every
// seed of tests/fuzz/corpus/<target>/ must be accepted (a seed is a valid
// file: it is what gives the fuzzer its coverage), and every input a fuzzer
// once crashed on, tests/fuzz/regressions/<target>/<outcome>-<name>, must now
// give its outcome ("refused" or "accepted") without any other exception.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "fuzz/fuzz_inputs.h"

namespace relock::fuzz {
namespace {
namespace fs = std::filesystem;

const fs::path kFuzzDir = fs::path(RELOCK_SOURCE_DIR) / "tests" / "fuzz";

std::vector<uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

const char* name_of(Outcome o) { return o == Outcome::kAccepted ? "accepted" : "refused"; }

class FuzzInputs : public ::testing::TestWithParam<Target> {};

TEST_P(FuzzInputs, EverySeedIsAcceptedByItsReader) {
  const Target& t = GetParam();
  const auto seeds = files_in(kFuzzDir / "corpus" / t.name);
  ASSERT_FALSE(seeds.empty()) << "no seeds in tests/fuzz/corpus/" << t.name;
  std::vector<bool> reader_seeded(t.readers.size(), false);
  for (const auto& p : seeds) {
    const auto b = bytes_of(p);
    ASSERT_FALSE(b.empty()) << p;
    reader_seeded[b[0] % t.readers.size()] = true;
    EXPECT_EQ(name_of(t.feed(b.data(), b.size())), std::string("accepted"))
        << p << " (" << reader_of(t, b.data(), b.size()) << ")";
  }
  // Each reader of the target gets a valid file to start from.
  for (std::size_t r = 0; r < t.readers.size(); ++r)
    EXPECT_TRUE(reader_seeded[r]) << t.name << ": no seed for " << t.readers[r];
}

TEST_P(FuzzInputs, EveryFoundInputGivesItsOutcome) {
  const Target& t = GetParam();
  for (const auto& p : files_in(kFuzzDir / "regressions" / t.name)) {
    const std::string file = p.filename().string();
    const std::string expected = file.substr(0, file.find('-'));
    ASSERT_TRUE(expected == "refused" || expected == "accepted") << p << ": name must start with refused- or accepted-";
    const auto b = bytes_of(p);
    Outcome got{};
    EXPECT_NO_THROW(got = t.feed(b.data(), b.size())) << p;
    EXPECT_EQ(name_of(got), expected) << p << " (" << reader_of(t, b.data(), b.size()) << ")";
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzInputs, ::testing::ValuesIn(targets()),
                         [](const ::testing::TestParamInfo<Target>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace relock::fuzz
