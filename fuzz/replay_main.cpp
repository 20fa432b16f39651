// Runs LLVMFuzzerTestOneInput on files (or every file of directories) without libFuzzer: the
// regression inputs of fuzz/regressions/ under plain ctest, with any compiler.
//   usage: fuzz_controller_replay FILE|DIR ...
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  long n = 0;
  for (int a = 1; a < argc; ++a) {
    std::vector<fs::path> files;
    if (!fs::exists(argv[a])) continue;  // an empty regression folder is not in git
    if (fs::is_directory(argv[a])) {
      for (const auto& e : fs::directory_iterator(argv[a]))
        if (e.is_regular_file()) files.push_back(e.path());
    } else {
      files.emplace_back(argv[a]);
    }
    for (const auto& f : files) {
      std::ifstream in(f, std::ios::binary);
      if (!in) {
        std::fprintf(stderr, "cannot read %s\n", f.string().c_str());
        return 2;
      }
      std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
      ++n;
    }
  }
  std::printf("replayed %ld inputs\n", n);
  return n > 0 ? 0 : 1;
}
