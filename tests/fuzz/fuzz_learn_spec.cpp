// libFuzzer target: the learn-spec reader either succeeds or throws InvalidInput (a FileError
// naming the spec); anything else is a bug. A spec that is read gives a valid parametrization
// (grey-box specs, with a "system", included).
#include <cstddef>
#include <cstdint>
#include <string>

#include "bomhe/engine/model_parametrization.hpp"
#include "io/file_error.hpp"
#include "io/learn_spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // "base" may name a file; keep the fuzzer away from devices that never end (/dev/zero).
  if (text.find("dev") != std::string::npos || text.find("proc") != std::string::npos) return 0;
  try {
    if (bomhe::io::is_grey_box_spec(text)) {
      // A grey-box spec that is read names valid constants and boxes.
      const bomhe::io::GreyBoxSpec spec = bomhe::io::parse_grey_box_spec(text, "fuzz.json");
      const bomhe::GreyBoxParametrization p = spec.parametrization();
      p.model(p.lower());
      return 0;
    }
    const bomhe::io::LearnSpec spec = bomhe::io::parse_learn_spec(text, "fuzz.json");
    const bomhe::ModelParametrization p = bomhe::io::make_parametrization(spec);
    if (p.dimension() > 0) p.model(p.lower());
  } catch (const bomhe::InvalidInput&) {
  }
  return 0;
}
