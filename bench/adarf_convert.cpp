// Converts AdaRF experiments (../shared/data/adarf) into relock's input
// files, every raw read kept, so that `relock tags` runs on them as on any
// recording:
//
//   relock_adarf_convert ROOT OUT [SPLIT [EXPERIMENT]]
//
// writes OUT/<split>/<experiment>/{reads.csv,trajectory.tum,tags.csv,antennas.ini}
// for the splits D1_test, D2_test, D2_train (or the one given). Only the
// reads of EPCs with a ground-truth position are kept (the stray tags'
// positions are unknown). OUT must lie outside the source tree: the data's
// licence does not allow committing it.
#include <cstdio>

#include "adarf.h"

using namespace relock;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s ROOT OUT [SPLIT [EXPERIMENT]]\n", argv[0]);
    return 2;
  }
  try {
    const fs::path root = argv[1], out = fs::weakly_canonical(argv[2]);
    const fs::path source = fs::weakly_canonical(RELOCK_SOURCE_DIR);
    const auto rel = out.lexically_relative(source);
    if (!rel.empty() && *rel.begin() != "..") throw Error(out.string() + ": inside the source tree; write to /tmp");
    std::vector<std::string> splits{"D1_test", "D2_test", "D2_train"};
    if (argc > 3) splits = {argv[3]};
    const auto truth = bench::adarf::read_truth((root / "ground_truth_tags.csv").string());
    const fs::path tmp = bench::adarf::extract_folder("relock_adarf_extract");
    for (const auto& ex : bench::adarf::list_experiments(root, splits)) {
      if (argc > 4 && ex.name != argv[4]) continue;
      const auto t = truth.find(ex.key());
      if (t == truth.end()) continue;
      std::set<std::string> epcs;
      for (const auto& tr : t->second) epcs.insert(tr.epc);
      const auto c = bench::adarf::convert(bench::adarf::read_raw(ex, tmp, epcs), t->second);
      bench::adarf::write(c, out / ex.split / ex.name);
      std::printf("%s/%s: %zu reads, %zu tags\n", ex.split.c_str(), ex.name.c_str(), c.reads.size(), c.tags.size());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
