// libFuzzer target: the learner's checkpoint reader either returns records that fit the box (in
// sequence, finite flag agreeing with the value) or throws InvalidInput naming file and line.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "bomhe/engine/checkpoint.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const bomhe::CheckpointBox box{bomhe::Vec::Zero(2), bomhe::Vec::Ones(2)};
  try {
    std::size_t kept = 0;
    bool newline = true;
    const auto records =
        bomhe::parse_checkpoint(text, "fuzz.jsonl", "00112233aabbccdd", box, &kept, &newline);
    if (kept > text.size()) std::abort();
    for (std::size_t i = 0; i < records.size(); ++i) {
      const auto& r = records[i];
      if (r.iteration != static_cast<int>(i) || r.x.size() != 2 || r.finite != std::isfinite(r.value))
        std::abort();
      if ((r.x.array() < 0).any() || (r.x.array() > 1).any()) std::abort();
    }
  } catch (const bomhe::InvalidInput&) {
  }
  return 0;
}
