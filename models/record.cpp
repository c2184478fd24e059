#include <cmath>
#include <string>

#include "bomhe/models/types.hpp"

namespace bomhe {

Vec Record::times() const { return t.size() ? t : Vec(Vec::LinSpaced(samples(), 0, samples() - 1)); }

void Record::validate() const {
  if (y.cols() == 0 || y.rows() == 0) throw InvalidInput("record: empty (no samples or no outputs)");
  if (t.size() != 0 && t.size() != y.cols())
    throw InvalidInput("record: t has " + std::to_string(t.size()) + " samples, y has " +
                       std::to_string(y.cols()));
  if (u.cols() != y.cols() && !(u.rows() == 0))
    throw InvalidInput("record: u has " + std::to_string(u.cols()) + " samples, y has " +
                       std::to_string(y.cols()));
  if (!u.allFinite()) {
    for (Eigen::Index k = 0; k < u.cols(); ++k)
      for (Eigen::Index i = 0; i < u.rows(); ++i)
        if (!std::isfinite(u(i, k)))
          throw InvalidInput("record: input u" + std::to_string(i + 1) + " at sample " + std::to_string(k) +
                             " is not finite");
  }
  if (t.size() && !t.allFinite()) throw InvalidInput("record: t contains a non-finite value");
  if (x.size() && (x.cols() != y.cols()))
    throw InvalidInput("record: x has " + std::to_string(x.cols()) + " samples, y has " +
                       std::to_string(y.cols()));
  if (x.size() && !x.allFinite()) throw InvalidInput("record: true state x contains a non-finite value");
}

}  // namespace bomhe
